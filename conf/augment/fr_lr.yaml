# Speed change + left/right mirror, no random root (paper Table 3, "FR + LR"): each clip keeps
# the root orientation it was loaded with.
name: fr_lr
rates: [20, 30, 40]
rate_method: interpolate
mirror: true
mirror_trans: true
root_draws: 0
root_mode: hemisphere
rotate_trans: false
time_reverse_prob: 0.0
