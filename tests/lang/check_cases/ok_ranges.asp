# Ranges of every shape: a num, a vec with one interval for both components or one each, unbounded ends.
actions Goto, Kick
input p_r : vec m in [-4.5, 4.5] x [-3, 3]   # the field
input v_r : vec m/s in [-2, 2]
input d : num m in [0, inf]
input s : num 1 in [-inf, 1e3]
input ok : bool
assert start == Goto && d > 1 => next != Kick
assert next == Kick => d < 0.5 || ok
assert norm(v_r) < 3

if start == Kick || d < 0.5 && ok: Kick
else: Goto
