# @package _global_
# MEVA with 90-frame windows (supp. Table 2, "+ 90 frames"): the VAE is trained on 90-frame
# windows (its decoder produces 90 frames); the video model trains (its windows follow
# model.seqlen) and evaluates (eval.window follows it too) on 90 frames, whatever the size
# preset's own window (quickstart 30, paper 90). Its VAE follows the preset's
# long_window_vae.window_curriculum (conf/config.yaml: none; quickstart: 1,000 steps on 30-frame
# crops first, since from scratch at W = 90 its recipe diverges).
# python src/run.py +ablation=window_90
model:
  seqlen: 90
vae:
  model:
    window: 90
  train:
    window_curriculum: ${long_window_vae.window_curriculum}
tags: [ablation, window_90]
