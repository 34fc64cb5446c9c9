# Reference deflector policy (soccer-deflector), written by hand.
# Wait for the pass; once the ball rolls, set up on its path; kick (one
# touch) when it is close, and stay in Kick.
actions Setup, Wait, Kick
input p_r : vec m                # robot position
input v_r : vec m/s              # robot velocity
input h_r : vec 1                # robot heading (unit vector)
input p_b : vec m                # ball position
input v_b : vec m/s              # ball velocity
input p_g : vec m                # centre of the goal to score in

if start == Kick || (dist(p_r, p_b) < 0.6 && norm(v_b) > 0.3): Kick
elif norm(v_b) > 0.3: Setup
else: Wait
