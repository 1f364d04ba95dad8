# @package _global_
# Not in the paper (issue #20): as +ablation=vae_encoder_code (the motion code is the VAE
# encoder's μ of per-frame coarse poses), but the encoder — started from the VAE stage's — trains
# on with the video losses; the decoder stays frozen (docs/models.md).
# python src/run.py +ablation=vae_encoder_tuned
model:
  motion_code: vae_encoder_tuned
  loss:
    w_coarse: 1.0
tags: [ablation, vae_encoder_tuned]
