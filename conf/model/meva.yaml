# MEVA (MEVA_REFERENCE §3-4): STE -> E_motion -> VME (the VAE decoder) -> MRR. Every value below
# is the paper's / released code's; experiment=quickstart changes sizes and budget (docs/models.md).
# The ablations flip the switches: +ablation=no_ste | vme_only | no_pretrained_vae | window_16.
name: meva
# STE on (false: E_motion and MRR read the raw features, +ablation=no_ste).
use_ste: true
# MRR on (false: the VME pose is the output, shape and camera still regressed, +ablation=vme_only).
use_mrr: true
# Build on the frozen `vae` stage artifact (false: train the decoder from scratch with the rest).
pretrained_vae: true
# Training window T; must not exceed the VAE's window W (its decoder produces W frames).
seqlen: ${vae.model.window}
# STE (sec. 3.3): nn.GRU(D, 1024, 2 layers, bidirectional) -> tanh -> Linear(2048, D) + input.
# hidden_size is per direction. The output size is D (the residual), filled in from the data.
encoder:
  hidden_size: 1024
  num_layers: 2
  bidirectional: true
  activation: tanh
  linear: true
  residual: true
# E_motion (sec. 3.4): nn.GRU(D, 512, 2 layers, bidirectional) -> tanh -> Linear(1024, latent),
# mean over time -> z. The output size is the VAE's latent size, filled in from the VAE; the GRU
# is as wide as that latent per direction (512 = 512 in the paper), so it scales with the VAE.
motion_encoder:
  hidden_size: ${vae.model.latent_dim}
  num_layers: 2
  bidirectional: true
  activation: tanh
  linear: true
  residual: false
  pooling: mean
# VAErec only (vae=vae_v1): the trainable first-frame MLP latent -> 256 (tanh) -> 144.
init_mlp_hidden: 256
# MRR (sec. 3.6): [feature, pose, shape, cam] -> fc1 -> dropout -> fc2 -> dropout -> residual
# heads (xavier gain 0.01), k = n_iter iterations; no activation between fc1 and fc2 (original).
regressor:
  hidden_dim: 1024
  n_iter: 3
  dropout: 0.5
  activation: none
  head_gain: 0.01
# sec. 4.1: 2D (confidence-weighted), 3D (pelvis-centred common-14), pose (rotation matrices),
# shape (betas).
loss:
  w_2d: 300.0
  w_3d: 300.0
  w_pose: 60.0
  w_shape: 0.06
# sec. 4.3: Adam (GEN_LR 5e-5, GEN_WD 0), ReduceLROnPlateau(factor 0.1, patience 5) on the
# validation PA-MPJPE each epoch, 100 epochs x 500 iterations, batches of 32 windows (the 2D
# share is video.data_2d_ratio), best epoch by validation PA-MPJPE.
training:
  lr: 5.0e-5
  weight_decay: 0.0
  batch_size: 32
  iters_per_epoch: 500
  epochs: 100
  lr_patience: 5
  lr_factor: 0.1
  # plateau: the paper's ReduceLROnPlateau above; cosine: per step from lr to 0 over
  # epochs x iters_per_epoch (the quickstart's short budget, issue #29).
  lr_schedule: plateau
  # Gradient-norm clipping (null = none, as the original).
  grad_clip_norm: null
  num_workers: 0
  # Windows per forward pass when validating/evaluating whole sequences.
  eval_chunk_size: 64
  # Validate (and step the LR schedule) every n epochs.
  val_every_n_epochs: 1
