# @package _global_
# The default experiment: small sizes that run in minutes on a laptop CPU.
body_demo:
  frames: 10000
  seed: 0

# The motion VAE at quickstart sizes (docs/vae.md explains each lever and what it measured).
vae:
  model:
    window: 30
    latent_dim: 64
    encoder_hidden: 256
    decoder_hidden: 256
    mlp_hidden: [256]
    init_mlp_hidden: [256]
    delta_decoding: true
    normalize: true
    decoder_initial_hidden: latent
  loss:
    kld_weight: 0.01
    kl_warmup_steps: 300
    initial_weight: 10.0
  optim:
    lr: 3.0e-3
  schedule:
    interval: step
    constant: 1000
    total: 2000
  train:
    batch_size: 64
    epoch_size: 6400
    max_epochs: 1000
    max_steps: 2000
    check_val_every_n_epoch: 2
    val_windows: 256
  eval:
    pca_windows: 4096

# `+ablation=window_90`'s own VAE at these sizes (supp. Table 2's MEVA-90; conf/config.yaml).
# From scratch at W = 90 and lr 3e-3 it diverges: seeds 0-2 all passed a loss of 1e5 by step
# 700 and seed 0 stopped on an infinite gradient norm at step 1425. With this curriculum, at the
# same 2,000 steps, steps 0-999 train on 30-frame crops of the 90-frame windows at lr 3e-3 and
# steps 1000-1999 on full windows at a third of it (docs/vae.md, "W = 90": experiment=vae_w90
# is the same recipe with 1,000 more steps at W = 30).
long_window_vae:
  window_curriculum: [[0, 30], [1000, 90, 0.33]]

# The video model at quickstart sizes: narrower encoder and regressor than the paper's (1024),
# a short budget (700 steps of 32 windows: 7 epochs x 100) with a learning rate raised for it and
# annealed per step from 1e-3 to 0 by a cosine (the paper: 5e-5 over 50,000 steps on a plateau
# schedule; lr_patience is read only by `model.training.lr_schedule=plateau`).
# 120 steps of 16 windows (an early preset) left MEVA at 147 mm MPJPE on `wild`, worse than a
# frame-wise MLP (110.8 mm, tests/benchmarks/calibrate_video.py). The previous budget, 10 epochs
# on the plateau schedule (patience 2), cost 1.4x the video stage's time for test metrics that
# are no better on any metric over 3 seeds of MEVA and VIBE (issue #29: docs/precision.md,
# "A cheaper quickstart recipe"; model.training.epochs=10 model.training.lr_schedule=plateau
# gives it back).
model:
  encoder:
    hidden_size: 256
  regressor:
    hidden_dim: 512
  init_mlp_hidden: 128
  training:
    lr: 1.0e-3
    batch_size: 32
    iters_per_epoch: 100
    epochs: 7
    lr_patience: 2
    lr_schedule: cosine
    eval_chunk_size: 64
