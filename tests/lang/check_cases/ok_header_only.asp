# A header alone is a sketch: synthesize the whole policy.
actions Wait, Go, Brake
input gap : num m
input v : num [1,-1,0]
input w : num rad
input f : num kg*m/s^2
input ok : bool
ops norm, dist, -, +, /, .x, sq
