# observe/motor lines: the observation model (docs/language.md#observation-model)
actions Accelerate, Cruise, Brake
input vel : num m/s
input decMax : num m/s^2
observe acc : num m/s^2
observe steer : vec 1   #! E221@1
observe light : num 1   #! E223@1 E223@1
motor Accelerate: acc ~ normal(vel, 1 m/s^2)   #! E222@32
motor Cruise: acc ~ normal(0, 1)
motor Brake: acc ~ normal(-decMax, 0.5)
motor Brake: light ~ normal(1, 0.1)
