# E217: keywords cannot be declared as names.
actions Wait, if, Go   #! E217@15
input start : num m   #! E217@7
input vec : vec m   #! E217@7
input gap : num m

if gap > 1: Go
else: Wait
