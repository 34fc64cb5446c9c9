actions Wait, Go, Brake
input gap : num m
input v : num m/s
input a_max : num m/s^2
input pos : vec m
input vel : vec m/s
input ok : bool

# E200: names that are neither inputs nor actions.
if speed > 1: Go   #! E200@4
elif gapp < 2: Brake   #! E200@6
else: Wait
