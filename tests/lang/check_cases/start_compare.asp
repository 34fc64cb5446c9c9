actions Wait, Go, Brake
input gap : num m
input v : num m/s
input a_max : num m/s^2
input pos : vec m
input vel : vec m/s
input ok : bool

# E207: `start` is compared only with an action name.
if start == v: Go   #! E207@13
elif start != 3: Brake   #! E207@15
elif start < Go: Brake   #! E207@6
elif gap > start: Brake   #! E207@6
else: Wait
