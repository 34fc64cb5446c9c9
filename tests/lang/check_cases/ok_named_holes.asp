actions Wait, Go, Brake
input gap : num m
input v : num m/s
input a_max : num m/s^2
input pos : vec m
input vel : vec m/s
input ok : bool

# Occurrences of a named hole are one hole.
if gap < ?x_near || ?e_f < ?x_near: Go
elif ?e_f > ?x: Brake
else: Wait
