# W219: comparisons that no state can make true (or false), from the operators' ranges.
actions Kick, Wait
input p_r : vec m
input p_b : vec m
input a : num 1

if dist(p_r, p_b) < -4: Kick   #! W219@4
elif cos(a) <= 1: Kick   #! W219@6
elif abs(a) + 1 > 0.5: Kick   #! W219@6
elif sq(a) >= 0 && norm(p_r) > 2: Kick   #! W219@6
elif dist(p_r, p_b) > 0.3 && a < 0.5: Wait
else: Wait
