actions Wait, Go, Brake
input gap : num m
input v : num m/s
input a_max : num m/s^2
input pos : vec m
input vel : vec m/s
input ok : bool

# E201: comparison of different dimensions.
if gap < v: Brake   #! E201@4
elif norm(vel) > a_max: Go   #! E201@6
elif dist(pos, pos) >= v: Go   #! E201@6
else: Wait
