# The braking task's reference (ldips run --env braking): brake once the
# remaining distance is close to the stopping distance sq(vel) / (2 decMax).
actions Accelerate, Cruise, Brake
input pos : num m                # position along the road
input vel : num m/s              # speed
input target : num m             # position of the stop line
input decMax : num m/s^2         # the deceleration Brake applies
input vMax : num m/s             # speed limit
input clock : num s              # time since the episode began (a distractor)
input lat : num m                # lateral offset in the lane (a distractor)

if start == Brake || (target - pos) * decMax / sq(vel) < 0.55: Brake
elif start == Cruise || vel > vMax: Cruise
else: Accelerate
