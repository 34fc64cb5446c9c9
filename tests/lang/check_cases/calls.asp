actions Wait, Go, Brake
input gap : num m
input v : num m/s
input a_max : num m/s^2
input pos : vec m
input vel : vec m/s
input ok : bool

# E203 wrong kind or dimension of argument, E204 arity, E211 unknown function.
if norm(gap) > 1: Go   #! E203@9
elif dist(pos, vel) > 1: Brake   #! E203@6
elif dist(pos) > 1: Brake   #! E204@6
elif abs(gap, v) > 1: Brake   #! E204@6
elif cos(gap) > 0: Brake   #! E203@10
elif hypot(gap) > 1: Brake   #! E211@6
elif dot(gap, vel) > 1: Brake   #! E203@10
else: Wait
