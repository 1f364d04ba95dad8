# @package _global_
# Not in the paper (issue #20): a latent-matching loss pulls E_motion's code z towards the frozen
# VAE encoder's μ of the ground-truth window (windows with SMPL labels in every frame), weight
# w_latent on the mean squared difference over the latent dimensions (docs/models.md).
# python src/run.py +ablation=latent_match
model:
  loss:
    w_latent: 10.0
tags: [ablation, latent_match]
