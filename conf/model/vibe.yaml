# VIBE (VIBE:lib/models/vibe.py; MEVA_REFERENCE sec. 3.3): a unidirectional GRU encoder and the
# same iterative regressor, initialised from the mean pose; no VAE. The network is VIBE's; the
# losses and training recipe are MEVA's (sec. 4), so both models get the same budget.
# experiment=quickstart changes sizes and budget (docs/models.md). +ablation=vibe | vibe_90.
name: vibe
# VIBE's DATASET.SEQLEN (16); +ablation=vibe_90 uses 90.
seqlen: 16
# nn.GRU(D, 1024, 2 layers) -> ReLU -> Linear(1024, D) + input (D filled in from the data).
encoder:
  hidden_size: 1024
  num_layers: 2
  bidirectional: false
  activation: relu
  linear: true
  residual: true
regressor:
  hidden_dim: 1024
  n_iter: 3
  dropout: 0.5
  activation: none
  head_gain: 0.01
# VIBE's motion discriminator (off: MEVA's comparison trains VIBE without it, as MEVA's own
# trainer does). On, it reads real motion windows of the `motion` corpus's training split.
discriminator:
  enabled: false
  hidden_size: 1024
  num_layers: 2
  attention_size: 1024
  attention_layers: 3
  attention_dropout: 0.2
loss:
  w_2d: 300.0
  w_3d: 300.0
  w_pose: 60.0
  w_shape: 0.06
  # VIBE's D_MOTION_LOSS_W (used only with the discriminator).
  w_motion_disc: 0.5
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
  grad_clip_norm: null
  num_workers: 0
  eval_chunk_size: 64
  val_every_n_epochs: 1
  # The discriminator's Adam (VIBE's MOT_DISCR: lr 1e-4, weight decay 1e-4).
  disc_lr: 1.0e-4
  disc_weight_decay: 1.0e-4
