# Paper Table 1: reconstruction of unseen motion by the motion VAE (MEVA_REFERENCE Appendix B).
# python src/report.py tables=table1_vae_reconstruction
title: Table 1 — VAE reconstruction on unseen motion
caption: >-
  The motion VAE (VAErecV2, full augmentation FR + LR + RR) encodes and decodes held-out motion
  windows (z = μ); the paper evaluates on 3DPW's train/val/test motion, which the VAE (trained on
  AMASS) never saw. Ours: the corpus's held-out val and test subjects. The static oracle (each
  window replaced by its own mean pose) and PCA (a linear auto-encoder with the VAE's code size)
  are our references, not rows of the paper.
stage: vae
seeds: [0, 1, 2]
# The same table on real mocap (issue #14): trained on Bandai-Namco + the CMU training subjects,
# scored on CMU performers it never saw (conf/motion/mocap.yaml), as the paper trains on AMASS
# and scores 3DPW's motion. Built as reports/table1_vae_reconstruction_mocap.md.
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
  - id: motion_vae
    label: Motion VAE
    overrides: []
    paper:
      3DPW train: {mpjpe: 72.7, pa_mpjpe: 52.3, accel_error: 8.9}
      3DPW val: {mpjpe: 72.1, pa_mpjpe: 52.9, accel_error: 9.3}
      3DPW test: {mpjpe: 58.7, pa_mpjpe: 43.9, accel_error: 8.2}
  - id: static_oracle
    label: Static oracle (reference)
    method: static_oracle
    in_paper: false
    overrides: []
  - id: pca
    label: PCA, same code size (reference)
    method: pca
    in_paper: false
    overrides: []
