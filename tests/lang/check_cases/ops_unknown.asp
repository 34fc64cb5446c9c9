# E210: `ops` names only known operators; E214 for a second ops line.
actions Wait, Go
input gap : num m
ops norm, dist, hypot, -, .z   #! E210@17 E210@27
ops +   #! E214@1
