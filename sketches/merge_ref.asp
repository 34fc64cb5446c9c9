# The merge task's generating rule (ldips run --env highway-merge): merge right into a
# gap of more than 32 m ahead and behind when neither car there is within 1 s of
# contact; otherwise keep the car (or the closure) ahead more than 1-2 s away.
# Inverse times to collision, (closing speed) / (centre distance) in 1/s, stay right
# when the cars move apart (negative) and read safe for the phantoms of missing cars.
# It does not depend on the current action (start).
actions LANE_RIGHT, IDLE, FASTER, SLOWER
input x : num m                  # ego position along the road
input y : num m                  # ego lateral position (0 left lane, 4 right lane)
input vx : num m/s               # ego velocity along the road
input vy : num m/s               # ego lateral velocity (+ towards the right)
input f_x : num m                # the nearest car ahead in the ego's lane (the closure counts as a stopped car)
input f_y : num m                # its lateral position
input f_vx : num m/s             # its velocity along the road
input f_vy : num m/s             # its lateral velocity
input b_x : num m                # the nearest car behind in the ego's lane
input b_y : num m                # its lateral position
input b_vx : num m/s             # its velocity along the road
input b_vy : num m/s             # its lateral velocity
input rf_x : num m               # the nearest car ahead in the lane to the ego's right
input rf_y : num m               # its lateral position
input rf_vx : num m/s            # its velocity along the road
input rf_vy : num m/s            # its lateral velocity
input rr_x : num m               # the nearest car behind in the lane to the ego's right
input rr_y : num m               # its lateral position
input rr_vx : num m/s            # its velocity along the road
input rr_vy : num m/s            # its lateral velocity

if (rf_x - x > 32 && x - rr_x > 32
    && (vx - rf_vx) / (rf_x - x) < 1 && (rr_vx - vx) / (x - rr_x) < 1): LANE_RIGHT
elif (vx - f_vx) / (f_x - x) < 0.5: FASTER
elif (vx - f_vx) / (f_x - x) < 1: IDLE
else: SLOWER
