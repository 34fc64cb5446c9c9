actions Wait, Go
input gap : num m

# ?x_n takes its dimension from the second comparison.
if ?x_n > 3 && gap < ?x_n: Go
else: Wait
