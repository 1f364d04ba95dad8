# @package _global_
# The VAE trained with random root rotation only (paper Table 3, "RR").
# python src/run.py +ablation=rr_only
defaults:
  - override /augment: rr
tags: [ablation, rr_only]
