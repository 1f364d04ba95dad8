# Random root rotation only (paper Table 3, "RR"): 3 root draws per clip, native rate, no
# mirror, no time reversal.
name: rr
rates: null
rate_method: interpolate
mirror: false
mirror_trans: true
root_draws: 3
root_mode: hemisphere
rotate_trans: false
time_reverse_prob: 0.0
