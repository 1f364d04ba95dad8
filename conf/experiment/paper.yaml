# @package _global_
# The paper's sizes (for a GPU): python src/run.py experiment=paper trainer=gpu
body_demo:
  frames: 10000
  seed: 0

# The motion VAE: conf/vae/vae_v2.yaml (or vae=vae_v1) already holds the paper's recipe exactly
# (W 90, latent 512, GRU 512, MLP [1024, 512], loss 1 / 20 / 0.1, Adam 1e-4, clip 5, batch 512,
# 500,000 windows per epoch, 1000 epochs with linear decay after 500). Only the evaluation's
# PCA reference is sized here: 512 components need more than 512 training windows.
vae:
  eval:
    pca_windows: 8192

# The video benchmark at the paper's feature size (ResNet-50's 2048-d pooled features) and with
# more filmed sequences; the video model keeps its paper defaults (conf/model/*.yaml).
video:
  feature_dim: 2048
  splits:
    train:
      wild3d: {sequences: 120}
      studio3d: {sequences: 240}
      wild2d: {sequences: 400}
    val:
      wild: {sequences: 40}
      studio: {sequences: 40}
    test:
      wild: {sequences: 40}
      studio: {sequences: 40}
