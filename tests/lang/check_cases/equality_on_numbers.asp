actions Wait, Go, Brake
input gap : num m
input v : num m/s
input a_max : num m/s^2
input pos : vec m
input vel : vec m/s
input ok : bool

# E216: == and != compare actions, not numbers.
if v == 1: Go   #! E216@4
elif gap != gap: Brake   #! E216@6
else: Wait
