# Input ranges (`in [lo, hi]` after the unit): what cannot be read is E113, on the range.
actions Goto, Kick
input p_r : vec m in [5, -5]   #! E113@22
input v_r : vec m/s in [0, 1] x [1, 2] x [3, 4]   #! E113@40
input q : num m in [0, 1] x [1, 2]   #! E113@27
input ok : bool in [0, 1]   #! E113@20
input w : num m in [0 1]   #! E113@20
input u : num m in [inf, 3]   #! E113@20
if true: Kick
else: Goto
