actions Wait, Go, Brake
input gap : num m
input v : num m/s
input a_max : num m/s^2
input pos : vec m
input vel : vec m/s
input ok : bool

# E202 for + and -; E212 when scalars meet vectors.
if v > 1: Go
elif gap + v > 2: Brake   #! E202@6
elif pos - vel.x > 0: Brake   #! E212@6
elif gap - v > 0: Brake   #! E202@6
else: Wait
