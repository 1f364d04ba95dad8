# No VAE augmentation (paper Table 3, "No Aug"): the clips at their loaded rate, stored root.
name: none
rates: null
rate_method: interpolate
mirror: false
mirror_trans: true
root_draws: 0
root_mode: hemisphere
rotate_trans: false
time_reverse_prob: 0.0
