actions Wait, Go, Brake
input gap : num m
input v : num m/s
input a_max : num m/s^2
input pos : vec m
input vel : vec m/s
input ok : bool

# E215: .x and .y take vectors.
if gap.x > 1: Go   #! E215@4
elif norm(vel).y > 1: Brake   #! E215@6
else: Wait
