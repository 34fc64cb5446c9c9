# The braking task's sketch with an observation model (issue 24): the recorded
# acceleration command per action, so demos/braking_unlabeled.csv (no start or next
# column) is labelled by EM while the thresholds are synthesized:
#   ldips synth sketches/braking_unlabeled.asp demos/braking_unlabeled.csv --labels-out L.csv
# Made by the benchmark's recipe (benchmarks/bench_unlabeled.py, noise 1 m/s^2, 8 episodes).
actions Accelerate, Cruise, Brake
input pos : num m                # position along the road
input vel : num m/s              # speed
input target : num m             # position of the stop line
input decMax : num m/s^2         # the deceleration Brake applies
input vMax : num m/s             # speed limit
input clock : num s              # time since the episode began (a distractor)
input lat : num m                # lateral offset in the lane (a distractor)
observe acc : num m/s^2          # the recorded acceleration command
motor Accelerate: acc ~ normal(2.5, 1 m/s^2)
motor Cruise: acc ~ normal(0, 1 m/s^2)
motor Brake: acc ~ normal(-decMax, 1 m/s^2)

if start == Brake || (target - pos) * decMax / sq(vel) < ?x: Brake
elif start == Cruise || vel / vMax > ?x: Cruise
else: Accelerate
