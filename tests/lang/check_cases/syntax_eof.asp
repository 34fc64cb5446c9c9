actions Wait, Go, Brake
input gap : num m
input v : num m/s
input a_max : num m/s^2
input pos : vec m
input vel : vec m/s
input ok : bool

# E102: the file ends in the middle of a policy.
if v > 1: Go   #! E102@26
