# The observation model's checks (docs/language.md#observation-model).
actions Accelerate, Cruise, Brake
input vel : num m/s
input decMax : num m/s^2
observe acc : num m/s^2
observe steer : vec 1
observe gear : num 1
observe light : num 1
motor Accelerate: acc ~ normal(vel, 1 m/s^2)
motor Cruise: acc ~ normal(0, 1 m/s)
motor Brake: acc ~ normal(-decMax, 0)
motor Brake: acc ~ normal(-decMax, 0.5)
motor Stop: acc ~ normal(0, 1)
motor Cruise: jerk ~ normal(0, 1)
motor Accelerate: gear ~ normal(start, 1)
motor Cruise: gear ~ normal(?e, 1)
motor Brake: gear ~ normal(vel / vel, 1)
motor Brake: light ~ normal(vel > 1, 1)
