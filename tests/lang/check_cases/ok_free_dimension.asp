actions Wait, Go, Brake
input gap : num m
input v : num m/s
input a_max : num m/s^2
input pos : vec m
input vel : vec m/s
input ok : bool

# The paper's Figure-1 sketch: ?e > ?x leaves the feature's dimension free.
if start == Go || ?e > ?x: Go
else: Wait
