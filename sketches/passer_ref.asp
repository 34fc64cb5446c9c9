# Driving passer (ldips run --env highway | highway-twoway): the reference policy (one-way road).
#
# Two lanes; lane "home" on the right, the passing lane on the left (on the
# two-way road it carries oncoming traffic). Inputs are ground truth from
# highway-env, in SI units, at 5 Hz. Gaps are bumper to bumper along the road;
# a car whose body overlaps the ego's lengthwise has a negative gap. "The
# other lane" is the passing lane when the ego is in its home lane and the
# home lane when it is in the passing lane.
#
# No car within the 400 m sense range reads as a phantom at 400 m that can
# never be hit: ahead it drives at 40 m/s (it pulls away), behind it stands
# still at 0 m/s (it never closes in).
#
# Skills: Cruise holds 30 m/s; Follow keeps 8 m + 1.5 s behind the car ahead;
# Pass moves to the passing lane, then speeds up to 35 m/s (it never brakes);
# Return merges back once the slot beside is clear (dropping back or pulling
# ahead until it is), then follows whatever is ahead. Each episode starts in
# Cruise.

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

# Sensible driving: pull out only into a safe gap (metres and seconds to the
# cars in the passing lane), merge back once the home lane has room, get back
# in when stuck behind a passing-lane car no faster than the home lane.
if start == Return && lat > 0.3: Return                               # finish a merge
elif left && gap_adj_rear > 10 && gap_adj_front / v_ego > 3: Return   # passed: room to merge
elif left && gap_front / v_ego < 2 && v_front - v_adj_front < 1: Return  # stuck: get back in
elif left && gap_front / v_ego < 2: Follow
elif left: Pass
elif (gap_front / v_ego < 2.5 && v_front < 28
      && gap_adj_rear > 10
      && (v_adj_rear < v_ego || gap_adj_rear / (v_adj_rear - v_ego) > 2.5)
      && gap_adj_front > 15
      && (v_adj_front - v_ego > 1 || gap_adj_front / (v_ego - v_adj_front) > 4)): Pass
elif gap_front / v_ego < 3: Follow
else: Cruise
