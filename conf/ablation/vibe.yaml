# @package _global_
# The VIBE baseline (16-frame windows, as VIBE's default): no VAE, no STE/E_motion/VME.
# python src/run.py +ablation=vibe
defaults:
  - override /model: vibe
model:
  seqlen: 16
tags: [ablation, vibe]
