actions Wait, Go, Brake
input gap : num m
input v : num m/s
input a_max : num m/s^2
input pos : vec m
input vel : vec m/s
input ok : bool

# E303: ?b is a whole condition.
if ?b + 1 > gap: Go   #! E303@4
elif ?b < 3: Brake   #! E303@6
elif norm(vel) * ?b_p > 1: Brake   #! E303@18
else: Wait
