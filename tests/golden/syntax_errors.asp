actions Wait, Go
input gap : num parsec
input v : num m/s

if v > 1 ||: Go
elif (gap > 1
      && v <): Wait
elif v > ?q: Go
else Wait
