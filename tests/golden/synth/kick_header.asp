# The Figure-1 attacker's header alone: `ldips synth` writes the whole policy (LDIPS-L3).
actions Goto, Inter, Kick
input p_r : vec m      # robot position
input v_r : vec m/s    # robot velocity
input p_b : vec m      # ball position
input v_b : vec m/s    # ball velocity

if start == Kick || dist(p_r, p_b) < 0.2 && dist(v_r, v_b) < 0.5: Kick
elif start != Kick && norm(v_b) < 1: Goto
else: Inter
