actions Wait, Go, Brake
input gap : num m
input v : num m/s
input a_max : num m/s^2
input pos : vec m
input vel : vec m/s
input ok : bool

# ?e inside arithmetic takes the dimension the operator requires.
if ?e - dist(pos, pos) > 0: Go
elif v > ?x_speed: Brake
elif ?e * gap > v: Brake
else: Wait
