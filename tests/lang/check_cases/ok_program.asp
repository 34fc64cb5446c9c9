actions Wait, Go, Brake
input gap : num m
input v : num m/s
input a_max : num m/s^2
input pos : vec m
input vel : vec m/s
input ok : bool

# A program: no holes.
if start == Brake && v > 0.5: Brake
elif gap / v < 2 && norm(vel) > 0.2: Brake
elif !ok || sq(v) / a_max > gap: Go
elif -gap < -3 && abs(vel.x) >= 1e-3: Go
elif sqrt(sq(gap) + sq(pos.x)) > .5 && cross(pos, vel) > 0 || dot(pos, vel) > 0: Wait
elif angle(vel) > 1 && sin(angle(pos)) < cos(0.5): Wait
else: Wait
