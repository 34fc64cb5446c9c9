actions Wait, Go, Brake
input gap : num m
input v : num m/s
input a_max : num m/s^2
input pos : vec m
input vel : vec m/s
input ok : bool

# E302: a threshold compared with a number or another threshold has no dimension.
if ?x < 3: Go   #! E302@4
elif ?x_a > ?x_b: Brake   #! E302@6
else: Wait
