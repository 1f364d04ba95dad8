# The paper's full VAE augmentation (Table 3, "FR + LR + RR"), with the released model's time
# reversal: 3 rates × (original, mirror) × 3 random roots per clip, windows reversed with p 0.5.
# rate_method: interpolate is the paper's up/down-sampling; stride is the original script's
# poses[::int(fps/rate)] (needs motion.fps=null so the clips keep their mocap rate).
name: full
rates: [20, 30, 40]
rate_method: interpolate
mirror: true
mirror_trans: true  # false = the original (keeps the unmirrored translation)
root_draws: 3
root_mode: hemisphere  # the original's yaw U[0, 2π), pitch U[π, 4π/3); sphere = uniform SO(3)
rotate_trans: false
time_reverse_prob: 0.5
