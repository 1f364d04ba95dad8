# @package _global_
# The VAE trained with speed change and mirroring, no random root (paper Table 3, "FR + LR").
# python src/run.py +ablation=fr_lr
defaults:
  - override /augment: fr_lr
tags: [ablation, fr_lr]
