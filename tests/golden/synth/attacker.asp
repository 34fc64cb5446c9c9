# Attacker sketch (soccer-attacker): the reference policy's shape, with
# every threshold and the Inter feature left as holes (cf. the paper's Figure 1).
actions Goto, Inter, Kick
input p_r : vec m                # robot position
input v_r : vec m/s              # robot velocity
input h_r : vec 1                # robot heading (unit vector)
input p_b : vec m                # ball position
input v_b : vec m/s              # ball velocity
input p_g : vec m                # centre of the goal to score in
ops norm, dist, -, +

if start == Kick && dist(p_r, p_b) < 1.8 || dist(p_r, p_b) < 0.229 && norm(v_r - v_b) < 0.086: Kick
elif norm(v_r) + norm(v_b) > 2.379: Inter
else: Goto
