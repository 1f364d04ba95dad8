# @package _global_
# A 16-frame temporal window (supp. Table 2, "+ 16 frames").
# python src/run.py +ablation=window_16
model:
  seqlen: 16
tags: [ablation, window_16]
