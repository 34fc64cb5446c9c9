actions Wait, Go, Brake
input gap : num m
input v : num m/s
input a_max : num m/s^2
input pos : vec m
input vel : vec m/s
input ok : bool

# E212: vector*vector needs dot or cross; only a scalar divides.
if norm(pos * vel) > 1: Go   #! E212@9
elif norm(pos / vel) > 1: Brake   #! E212@11
else: Wait
