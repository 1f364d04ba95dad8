# @package _global_
# Not in the paper (issue #20): E_motion's code gets a fixed per-dimension shift and scale so that
# it starts with the mean and spread of the frozen VAE's μ on the training windows
# (meva.training.latent_init; docs/models.md).
# python src/run.py +ablation=latent_init
model:
  latent_init: vae_mu
tags: [ablation, latent_init]
