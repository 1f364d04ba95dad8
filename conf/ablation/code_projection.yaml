# @package _global_
# Not in the paper (issue #20): as vae_encoder_code (the motion code is the frozen VAE encoder's μ
# of per-frame coarse poses), and that μ is then refined by 20 Adam steps (lr 0.1) on the code
# alone until the decoded window's pelvis-centred joints fit the coarse poses' joints: the coarse
# motion projected onto the decoder's manifold (MEVA.project_code; straight-through, so the coarse
# regressor still learns through the VME). It projects in validation and evaluation; training
# takes 0 steps (train_steps, issue #29): the model trains as vae_encoder_code, on the encoder's
# μ, at 1.64× the paper recipe's video stage instead of G1's 3.5–4.8×, and its VME still
# reproduces 31.5 % of `wild`'s motion (docs/models.md, "Does the VME decode motion?").
# model.code_projection.train_steps=20 is G1 (the projection in training too).
# python src/run.py +ablation=code_projection
model:
  motion_code: vae_encoder
  loss:
    w_coarse: 1.0
  code_projection:
    steps: 20
    lr: 0.1
    train_steps: 0
tags: [ablation, code_projection]
