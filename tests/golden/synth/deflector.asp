# Deflector sketch (soccer-deflector): the reference policy's shape with
# holes for the thresholds and the Setup feature.
actions Setup, Wait, Kick
input p_r : vec m                # robot position
input v_r : vec m/s              # robot velocity
input h_r : vec 1                # robot heading (unit vector)
input p_b : vec m                # ball position
input v_b : vec m/s              # ball velocity
input p_g : vec m                # centre of the goal to score in
ops norm, dist, -, +

if start == Kick || dist(p_r, p_b) < 0.1 && norm(v_b) > 2.15: Kick
elif norm(v_r) > 0.0011: Setup
else: Wait
