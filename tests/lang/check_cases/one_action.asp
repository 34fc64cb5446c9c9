# E214: a policy needs two or more actions.
actions Go   #! E214@1
input gap : num m
