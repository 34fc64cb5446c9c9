# E110: unreadable units, units on bool inputs, missing units.
actions Wait, Go
input g : num parsec   #! E110@15
input h : num m s   #! E110@17
input b : bool m   #! E110@16
input c : num   #! E110@7
input d : vec [1,2]   #! E110@15
input e : num m/s^x   #! E110@18
input f : num kg*m/s^2
