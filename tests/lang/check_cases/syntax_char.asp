# E100/E101 on characters the language has no use for.
actions Wait, Go, $Run   #! E100@19
input gap : num m

if gap > 1 @ 2: Go   #! E100@12
else: Wait
