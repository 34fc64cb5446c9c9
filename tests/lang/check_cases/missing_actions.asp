input gap : num m   #! E214@1

if gap > 1: Go
else: Wait
