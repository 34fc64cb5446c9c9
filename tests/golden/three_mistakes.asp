# Three different mistakes: an undeclared name, a dimension error, an unknown action.
actions Wait, Go, Brake
input gap : num m      # distance to the car ahead
input v : num m/s      # own speed
input pos : vec m

if speed > 1: Go
elif gap + v > 2: Brake
elif dist(pos, pos) > norm(pos) && v > 1: Stop
else: Wait
