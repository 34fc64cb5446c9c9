actions Wait, Go, Brake
input gap : num m
input v : num m/s
input a_max : num m/s^2
input pos : vec m
input vel : vec m/s
input ok : bool

# E205 a scalar where a condition is needed; E206 a condition inside arithmetic.
if v: Go   #! E205@4
elif !gap: Brake   #! E205@7
elif ok && v: Brake   #! E205@12
elif (v > 1) + 2 > 1: Brake   #! E206@7
elif ok > 1: Brake   #! E206@6
else: Wait
