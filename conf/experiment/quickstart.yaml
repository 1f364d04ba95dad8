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

# The video model at quickstart sizes: narrower encoder and regressor than the paper's (1024),
# a short budget (1,000 steps of 32 windows, about 5 min on 2 free cores) and a learning rate
# raised for it (the paper: 5e-5 over 50,000 steps), plateau patience 2 epochs for 10 epochs.
# 120 steps of 16 windows (the previous preset) left MEVA at 147 mm MPJPE on `wild`, worse than
# a frame-wise MLP (110.8 mm, tests/benchmarks/calibrate_video.py); with this budget the
# validation MPJPE was 95.8 mm after 6 of the 10 epochs (test numbers: reports/table2_sota.md).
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
    epochs: 10
    lr_patience: 2
    eval_chunk_size: 64
