# @package _global_
# The motion VAE at the paper's window, W = 90, on a CPU: experiment=quickstart (sizes, levers,
# video model) with a short-window curriculum. Steps 0-1999 train on random 30-frame crops of
# the 90-frame windows at lr 3e-3; from step 2000 on full windows at a third of it (1e-3),
# constant to step 2500, then linear decay to 3000. Validation and evaluation use full windows.
#   python src/run.py stage=vae experiment=vae_w90
# Measured (motion=synthetic, seed 0, 3,000 steps of 64 windows, 577 s on one thread), MPJPE /
# PA-MPJPE in mm on held-out subjects (random root, 48 windows per split):
#   val  VAE 44.6 / 38.4, PCA (64-d) 52.9 / 28.9, static oracle 82.1 / 65.8
#   test VAE 38.7 / 32.2, PCA (64-d) 47.8 / 27.7, static oracle 76.9 / 63.0
# (MPJPE 16 % / 19 % below PCA; accel 3.57 / 3.27 against the ground truth's 3.31 / 2.76). The
# same wall time without the curriculum (1,800 steps at W = 90) gave 52.4 / 47.1 MPJPE.
# docs/vae.md, "Experiments", has every setting tried.
defaults:
  - quickstart
  - _self_

vae:
  model:
    window: 90
  schedule:
    constant: 2500
    total: 3000
  train:
    max_steps: 3000
    # [from_step, window, lr_scale]
    window_curriculum: [[0, 30], [2000, 90, 0.33]]
