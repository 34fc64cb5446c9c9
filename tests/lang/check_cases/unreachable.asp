actions Wait, Go, Brake
input gap : num m
input v : num m/s
input a_max : num m/s^2
input pos : vec m
input vel : vec m/s
input ok : bool

# W218: branches after an always-true condition are unreachable (a warning only).
if v > 1: Go
elif true || ok: Brake
elif v < 1: Go   #! W218@1
elif gap > 2: Brake   #! W218@1
else: Wait
