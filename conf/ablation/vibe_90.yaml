# @package _global_
# VIBE with 90-frame windows (supp. Table 2, "VIBE + 90 frames").
# python src/run.py +ablation=vibe_90
defaults:
  - override /model: vibe
model:
  seqlen: 90
tags: [ablation, vibe_90]
