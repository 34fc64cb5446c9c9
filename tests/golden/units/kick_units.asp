# The paper's Figure-1 attacker: go to the ball, intercept it when it moves
# fast, kick when close to it and moving with it. Figure 1(c): the sketch,
# with a threshold hole per comparison and a feature hole for interception.
actions Goto, Inter, Kick
input p_r : vec cm      # robot position
input v_r : vec km/h    # robot velocity
input p_b : vec cm      # ball position
input v_b : vec km/h    # ball velocity

if start == Kick || dist(p_r, p_b) < 20 && norm(v_r - v_b) < 1.8: Kick
elif norm(v_b) > 3.6: Inter
else: Goto
