actions Wait, Go, Brake
input gap : num m
input v : num m/s
input a_max : num m/s^2
input pos : vec m
input vel : vec m/s
input ok : bool
input mass : num kg

# E213: the square root of an odd dimension does not exist.
if sqrt(gap) > 1: Go   #! E213@9
elif sqrt(sq(gap) * v) > 1: Brake   #! E213@11
elif sqrt(sq(gap)) > 1: Brake
elif sqrt(mass) > 1: Go   #! E213@11
elif sqrt(sq(gap) * mass) > 2: Go   #! E213@11
elif sqrt(sq(mass) * sq(v)) > 3: Brake
else: Wait
