# Random root rotation only (paper Table 3, "RR").
name: rr
