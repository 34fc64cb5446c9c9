actions Wait, Go, Brake
input gap : num m
input v : num m/s
input a_max : num m/s^2
input pos : vec m
input vel : vec m/s
input ok : bool

# Three different mistakes, three located errors.
if speed > 1: Go   #! E200@4
elif gap + v > 2: Brake   #! E202@6
elif v > 1: Stop   #! E208@13
else: Wait
