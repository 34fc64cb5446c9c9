actions Wait, Go, Brake
input gap : num m
input v : num m/s
input a_max : num m/s^2
input pos : vec m
input vel : vec m/s
input ok : bool

# E100 unexpected token, E103 malformed hole, E104 malformed number; each statement separately.
if v > 1 ||: Go   #! E100@12
elif v > ?q: Brake   #! E103@10
elif v > 1e999: Brake   #! E104@10
elif pos.z > 1: Brake   #! E100@10
elif v > > 1: Brake   #! E100@10
else Wait   #! E100@6
