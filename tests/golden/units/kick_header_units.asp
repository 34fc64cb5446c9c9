# The Figure-1 attacker's header alone: `ldips synth` writes the whole policy (LDIPS-L3).
actions Goto, Inter, Kick
input p_r : vec cm      # robot position
input v_r : vec km/h    # robot velocity
input p_b : vec cm      # ball position
input v_b : vec km/h    # ball velocity

if start == Kick || dist(p_r, p_b) < 20 && dist(v_r, v_b) < 1.8: Kick
elif start != Kick && norm(v_b) < 3.6: Goto
else: Inter
