actions Wait, Go, Brake
input gap : num m
input v : num m/s
input a_max : num m/s^2
input pos : vec m
input vel : vec m/s
input ok : bool

# E209: every name is declared once.
input gap : num s   #! E209@7
input Go : num m   #! E209@7

if v > 1: Go
else: Wait
