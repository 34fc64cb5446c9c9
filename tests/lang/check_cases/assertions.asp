# `assert` lines: conditions over the inputs, start and next (the decided action), without holes.
actions Goto, Inter, Kick
input v_r : vec m/s
input d : num m
assert next == Kick => v_r > 1   #! E206@24
assert nxt == Kick   #! E200@8 E216@8
assert ?x > 3   #! E220@8
assert next == Jump   #! E208@16
assert next   #! E205@8
assert d => next == Kick   #! E205@8
if true: Kick
else: Goto
