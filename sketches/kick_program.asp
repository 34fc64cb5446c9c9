# The ground truth behind demos/kick*.csv: Figure 1(b) with its thresholds.
actions Goto, Inter, Kick
input p_r : vec m      # robot position
input v_r : vec m/s    # robot velocity
input p_b : vec m      # ball position
input v_b : vec m/s    # ball velocity

if start == Kick || (dist(p_r, p_b) < 0.2 && norm(v_r - v_b) < 0.5): Kick
elif norm(v_b) > 1: Inter
else: Goto
