actions Wait, Go, Brake
input gap : num m
input v : num m/s
input vel : vec m/s

if ?x < 3: Go
elif ?e_f > gap && ?e_f > v: Brake
elif norm(vel * ?x) > 1 || ?b + 1 > 0: Brake
elif true: Wait
elif start == v: Go
else: Wait
