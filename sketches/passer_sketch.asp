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

if start == Return && lat > ?x_1: Return
elif left && gap_adj_rear > ?x_2 && gap_adj_front / v_ego > ?x_3: Return
elif left && gap_front / v_ego < ?x_4 && v_front - v_adj_front < ?x_5: Return
elif left && gap_front / v_ego < ?x_6: Follow
elif left: Pass
elif (gap_front / v_ego < ?x_7 && v_front < ?x_8
      && gap_adj_rear > ?x_9
      && (v_adj_rear < v_ego || gap_adj_rear / (v_adj_rear - v_ego) > ?x_10)
      && gap_adj_front > ?x_11
      && (v_adj_front - v_ego > ?x_12 || gap_adj_front / (v_ego - v_adj_front) > ?x_13)): Pass
elif gap_front / v_ego < ?x_14: Follow
else: Cruise
