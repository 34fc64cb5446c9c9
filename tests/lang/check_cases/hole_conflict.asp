actions Wait, Go, Brake
input gap : num m
input v : num m/s
input a_max : num m/s^2
input pos : vec m
input vel : vec m/s
input ok : bool

# E301: one named hole asked to have two dimensions.
if gap < ?x_near && v < ?x_near: Go   #! E301@25
elif ?e_f > gap && ?e_f > v: Brake   #! E301@20
elif ?e_g + gap > 0 && ?e_g - v > 0: Brake   #! E301@24
else: Wait
