# @package _global_
# The VIBE baseline (16-frame windows, as VIBE's default).
# python src/run.py +ablation=vibe
defaults:
  - override /model: vibe
tags: [ablation, vibe]
