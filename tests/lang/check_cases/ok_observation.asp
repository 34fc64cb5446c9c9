# The braking task's observation model: the recorded acceleration command.
actions Accelerate, Cruise, Brake
input pos : num m
input vel : num m/s
input target : num m
input decMax : num m/s^2
input vMax : num m/s
observe acc : num m/s^2
motor Accelerate: acc ~ normal(2.5, 1 m/s^2)
motor Cruise: acc ~ normal(0, 1 m/s^2)
motor Brake: acc ~ normal(-decMax, 1 m/s^2)

if start == Brake || (target - pos) * decMax / sq(vel) < 0.55: Brake
elif start == Cruise || vel > vMax: Cruise
else: Accelerate
