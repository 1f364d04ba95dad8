# @package _global_
# Tiny sizes for CI smoke runs and end-to-end tests: every stage in seconds, numbers meaningless.
#   python src/run.py experiment=ci trainer=ci
body_demo:
  frames: 1000
  seed: 0
motion:
  subjects_per_split: {train: 3, val: 1, test: 1}
  clips_per_subject: 1
  seconds: 3
video:
  feature_dim: 16
  backbone:
    hidden_dim: 32
  splits:
    train:
      wild3d: {sequences: 2, frames: 40}
      studio3d: {sequences: 2, frames: 40}
      wild2d: {sequences: 2, frames: 40}
    val:
      wild: {sequences: 2, frames: 40}
      studio: {sequences: 2, frames: 40}
    test:
      wild: {sequences: 2, frames: 40}
      studio: {sequences: 2, frames: 40}
vae:
  model:
    window: 12
    latent_dim: 4
    encoder_hidden: 8
    decoder_hidden: 8
    mlp_hidden: [8]
    init_mlp_hidden: [8]
  train:
    batch_size: 8
    epoch_size: 16
    max_epochs: 2
    check_val_every_n_epoch: 1
    val_windows: 4
  eval:
    pca_windows: 32
  optim:
    lr: 1.0e-3
model:
  encoder:
    hidden_size: 8
  regressor:
    hidden_dim: 16
  training:
    batch_size: 4
    iters_per_epoch: 3
    epochs: 2
    lr: 1.0e-3
    eval_chunk_size: 4
