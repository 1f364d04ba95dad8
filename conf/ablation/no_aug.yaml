# @package _global_
# The VAE trained without augmentation (paper Table 3, "No Aug").
# python src/run.py +ablation=no_aug
defaults:
  - override /augment: none
tags: [ablation, no_aug]
