# Ground truth of demos/pips/stopgo_*.json (see demos/pips/generate.py).
actions Go, Slow, Stop
input d_person      : num m
input v             : num m/s
input p_robot       : vec m
input person_moving : bool

if d_person < 1: Stop
elif start == Stop && d_person < 1.5: Stop
elif d_person < 3: Slow
elif start == Slow && d_person < 3.5: Slow
else: Go
