# E209 within the actions line, and E214 for a second actions line.
actions Wait, Go, Wait   #! E209@19
actions Stop, Run   #! E214@1
input gap : num m

if gap > 1: Go
else: Wait
