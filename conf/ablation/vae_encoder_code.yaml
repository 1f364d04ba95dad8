# @package _global_
# Not in the paper (issue #20): the motion code is the frozen VAE encoder's μ of per-frame coarse
# poses instead of E_motion's GRU over the window's features. A coarse regressor (MRR's
# architecture, from the VAE's mean pose) estimates each frame's pose from the STE features, with
# the paper's losses on its own output (weight w_coarse); its window of poses, as exact 6D, goes
# through the encoder the VAE stage trained, the decoder turns μ into the VME motion, and MRR
# refines it as in the paper (docs/models.md, "Does the VME decode motion?").
# python src/run.py +ablation=vae_encoder_code
model:
  motion_code: vae_encoder
  loss:
    w_coarse: 1.0
tags: [ablation, vae_encoder_code]
