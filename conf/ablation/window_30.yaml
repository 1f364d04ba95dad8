# @package _global_
# MEVA with 30-frame windows (supp. Table 2, "+ 30 frames"): the VAE is trained on 30-frame
# windows (its decoder produces 30 frames); the video model trains (its windows follow
# model.seqlen) and evaluates (eval.window follows it too) on 30 frames, whatever the size
# preset's own window (quickstart 30, paper 90).
# python src/run.py +ablation=window_30
model:
  seqlen: 30
vae:
  model:
    window: 30
tags: [ablation, window_30]
