# Speed change + left/right mirror, no random root (paper Table 3, "FR + LR").
name: fr_lr
