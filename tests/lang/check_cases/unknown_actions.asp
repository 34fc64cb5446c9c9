actions Wait, Go, Brake
input gap : num m
input v : num m/s
input a_max : num m/s^2
input pos : vec m
input vel : vec m/s
input ok : bool

# E208: branch actions and `start ==` must name declared actions.
if v > 1: Stop   #! E208@11
elif start == Halt: Go   #! E208@15
else: Run   #! E208@7
