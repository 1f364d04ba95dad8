# @package _global_
# MEVA with the VAE decoder trained from scratch with the rest (paper Table 4).
# python src/run.py +ablation=no_pretrained_vae
model:
  pretrained_vae: false
tags: [ablation, no_pretrained_vae]
