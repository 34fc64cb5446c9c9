# The passer reference's structure with every threshold left as a hole (L1):
# `ldips synth sketches/passer_sketch.asp demos/passer.csv` recovers them.
actions Cruise, Follow, Pass, Return
input v_ego : num m/s            # ego speed
input gap_front : num m          # bumper gap to the car ahead in the ego's lane
input v_front : num m/s          # its speed along the road (<0 oncoming)
input gap_rear : num m           # bumper gap to the car behind in the ego's lane
input v_rear : num m/s           # its speed
input gap_adj_front : num m      # the same, ahead in the other lane (<0: alongside)
input v_adj_front : num m/s      # its speed
input gap_adj_rear : num m       # the same, behind in the other lane
input v_adj_rear : num m/s       # its speed
input lat : num m                # offset from the home-lane centre, + towards the passing lane
input left : bool                # the ego is in the passing lane

if start == Return && lat > 0.08: Return
elif left && gap_adj_rear > -2.7 && gap_adj_front / v_ego > 11.5: Return
elif left && gap_front / v_ego < -4 && v_front - v_adj_front < -47: Return
elif left && gap_front / v_ego < 2.067: Follow
elif left: Pass
elif gap_front / v_ego < 4 && v_front < 30 && gap_adj_rear > 10 && (v_adj_rear < v_ego || gap_adj_rear / (v_adj_rear - v_ego) > 2) && gap_adj_front > 20.8 && (v_adj_front - v_ego > 0 || gap_adj_front / (v_ego - v_adj_front) > 0): Pass
elif gap_front / v_ego < 3: Follow
else: Cruise
