# VAErecV2, the released motion VAE (MEVA_REFERENCE §1.4): the decoder predicts its first frame
# from z. Every value below is the paper's recipe (vae_rec_2); experiment=quickstart changes the
# sizes, budget and levers (see docs/vae.md). python src/run.py stage=vae vae=vae_v2
name: vae_v2
model:
  pose_dim: 144  # 24 joints × 6D
  window: 90  # W = t_total
  latent_dim: 512  # nz
  encoder_hidden: 512  # bidirectional GRU output (256 per direction)
  decoder_hidden: 512  # decoder GRU cell
  mlp_hidden: [1024, 512]  # encoder and decoder MLPs (tanh)
  init_mlp_hidden: [1024, 512]  # first-frame MLP (ReLU), VAErecV2 only
  initial_frame: predicted  # predicted = VAErecV2, given = VAErec
  # Levers (off in the paper recipe): decode frame-to-frame changes; standardise each of the
  # 144 dimensions with training statistics.
  delta_decoding: false
  normalize: false
  decoder_initial_hidden: zeros  # zeros (the original) | latent (h_0 = tanh(W z + b))
  decoder_time_periods: []  # frames; sin/cos(2π t / period) of the step as extra decoder input
loss:
  recon_weight: 1.0  # summed squared error / B
  root_weight: 20.0  # + root 6D squared error / B (root total weight 21)
  kld_weight: 0.1  # β on KLD / B
  root_dims: 6
  space: raw  # raw | normalized (squared error on standardised dims)
  kl_warmup_steps: 0  # linear β ramp over this many steps (0 = off)
  initial_weight: 0.0  # weight of Σ(predicted first frame − X_0)² / B (VAErecV2; 0 = off)
optim:
  lr: 1.0e-4  # Adam, default betas, no weight decay (vae_rec_1: 3e-4)
  grad_clip_norm: 5.0
schedule:
  interval: epoch  # epoch | step
  constant: 500  # lr constant for 500 epochs ...
  total: 1000  # ... then linear decay to 1000
train:
  batch_size: 512
  epoch_size: 500000  # random windows per epoch
  max_epochs: 1000
  max_steps: -1  # -1 = no step limit
  # [[from_step, window], ...]: train on random crops of that length from that step on
  # (a lever; [] = always full windows).
  window_curriculum: []
  normalize_min_std: 0.05  # floor of the per-dimension std when model.normalize is on
  # A VAE checkpoint (same architecture; window may differ) to start from, e.g. to fine-tune a
  # VAE pretrained on another corpus; its normalisation statistics are kept. null = scratch.
  init_from: null
  num_workers: 0
  val_windows: 512  # validation windows (val split, random root) for val/* and best.ckpt
  check_val_every_n_epoch: 10
  monitor: val/mse
  progress_refresh: 10
eval:
  splits: [val, test]  # held-out splits of the corpus (the paper's 3DPW columns)
  root_mode: hemisphere  # random root per window as 3DPW stores it; null = stored root
  root_seed: 0
  pca_windows: 8192  # training windows the PCA reference is fitted on (0 = no PCA)
  max_windows: null  # evenly spaced subset per split (null = every window)
