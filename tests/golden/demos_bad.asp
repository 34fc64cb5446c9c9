actions Wait, Go
input gap : num m
input ok : bool
