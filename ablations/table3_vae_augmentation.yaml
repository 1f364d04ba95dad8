# Paper Table 3: the VAE's data augmentation (MEVA_REFERENCE §2, §8, Appendix B).
# python src/report.py tables=table3_vae_augmentation
title: Table 3 — VAE data augmentation
caption: >-
  The motion VAE trained with no augmentation, random root rotation only (RR), speed change and
  left/right mirroring (FR + LR), and all three (FR + LR + RR, the paper's and the default);
  reconstruction of held-out motion as in Table 1, each window's root re-oriented as 3DPW stores
  it (a camera-frame root), which is what RR prepares the VAE for.
stage: vae
seeds: [0, 1, 2]
# The same table on real mocap (issue #14): trained on Bandai-Namco + the CMU training subjects,
# scored on CMU performers it never saw (conf/motion/mocap.yaml), as the paper trains on AMASS
# and scores 3DPW's motion. Built as reports/table3_vae_augmentation_mocap.md.
corpora:
  - id: mocap
    label: "real mocap: Bandai-Namco + CMU, held-out CMU performers"
    overrides: [motion=mocap]
metrics:
  - {id: mpjpe, label: MPJPE, unit: mm}
  - {id: pa_mpjpe, label: PA-MPJPE, unit: mm}
  - {id: accel_error, label: ACC-ERR, unit: mm/frame²}
datasets:
  - id: train
    paper: 3DPW train
    ours: null
    note: >-
      no counterpart: the corpus's train split is the VAE's own training motion, not unseen motion
  - {id: val, paper: 3DPW val, ours: val}
  - {id: test, paper: 3DPW test, ours: test}
rows:
  - id: no_aug
    label: No Aug
    overrides: ["+ablation=no_aug"]
    paper:
      3DPW train: {mpjpe: 200.2, pa_mpjpe: 86.0, accel_error: 15.9}
      3DPW val: {mpjpe: 181.7, pa_mpjpe: 90.5, accel_error: 15.8}
      3DPW test: {mpjpe: 172.8, pa_mpjpe: 75.2, accel_error: 14.1}
  - id: rr
    label: RR
    overrides: ["+ablation=rr_only"]
    paper:
      3DPW train: {mpjpe: 146.3, pa_mpjpe: 78.0, accel_error: 12.1}
      3DPW val: {mpjpe: 133.9, pa_mpjpe: 81.2, accel_error: 13.0}
      3DPW test: {mpjpe: 115.0, pa_mpjpe: 70.4, accel_error: 11.0}
  - id: fr_lr
    label: FR + LR
    overrides: ["+ablation=fr_lr"]
    paper:
      3DPW train: {mpjpe: 291.0, pa_mpjpe: 63.03, accel_error: 14.7}
      3DPW val: {mpjpe: 308.8, pa_mpjpe: 66.1, accel_error: 16.1}
      3DPW test: {mpjpe: 261.9, pa_mpjpe: 58.9, accel_error: 13.3}
  - id: fr_lr_rr
    label: FR + LR + RR
    overrides: []
    paper:
      3DPW train: {mpjpe: 72.7, pa_mpjpe: 52.3, accel_error: 8.9}
      3DPW val: {mpjpe: 72.1, pa_mpjpe: 52.9, accel_error: 9.3}
      3DPW test: {mpjpe: 58.7, pa_mpjpe: 43.9, accel_error: 8.2}
