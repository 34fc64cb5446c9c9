actions Wait, Go, Brake
input gap : num m
input v : num m/s
input a_max : num m/s^2
input pos : vec m
input vel : vec m/s
input ok : bool

# Newlines inside parentheses do not end a statement.
if (sq(v) / a_max > gap
    || norm(vel) * gap / v > ?x
    # a comment inside
    ): Brake
elif ?b: Go
elif ?b_named && ok: Go
else: Wait
