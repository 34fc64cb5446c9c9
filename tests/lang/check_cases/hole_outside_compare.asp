actions Wait, Go, Brake
input gap : num m
input v : num m/s
input a_max : num m/s^2
input pos : vec m
input vel : vec m/s
input ok : bool

# E300: ?x only as one side of a comparison.
if ?x + gap > 1: Go   #! E300@4
elif norm(vel * ?x) > 1: Brake   #! E300@17
else: Wait
