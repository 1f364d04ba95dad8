# @package _global_
# MEVA with 16-frame windows (supp. Table 2, "+ 16 frames"): the VAE is trained on 16-frame
# windows (its decoder produces 16 frames); the video model trains (its windows follow
# model.seqlen) and evaluates (eval.window follows it too) on 16 frames.
# python src/run.py +ablation=window_16
model:
  seqlen: 16
vae:
  model:
    window: 16
tags: [ablation, window_16]
