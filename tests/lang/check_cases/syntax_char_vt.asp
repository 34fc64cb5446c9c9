# E101: a character no token can start with (here a vertical tab).
actions Wait, Go
input gap : num m

if gap > 1: Go   #! E101@11
else: Wait
