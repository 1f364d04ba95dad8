# @package _global_
# MEVA with 90-frame windows (supp. Table 2, "+ 90 frames"): the VAE is trained on 90-frame
# windows (its decoder produces 90 frames); the video model trains (its windows follow
# model.seqlen) and evaluates (eval.window follows it too) on 90 frames, whatever the size
# preset's own window (quickstart 30, paper 90).
# python src/run.py +ablation=window_90
model:
  seqlen: 90
vae:
  model:
    window: 90
tags: [ablation, window_90]
