# Paper supplementary Table 2: the temporal window (MEVA_REFERENCE §8, Appendix B).
# python src/report.py tables=supp_table2_window
title: Supplementary Table 2 — temporal window
caption: >-
  VIBE trained and evaluated on 16-frame windows (its default) and on 90-frame windows, and MEVA
  on 16-, 30- and 90-frame windows: each MEVA row trains its own VAE on windows of that length
  (+ablation=window_W; MEVA's window follows its VAE's), whatever the size preset's window; at
  quickstart sizes the 90-frame VAE trains its first 1,000 steps on 30-frame crops (from scratch
  at W = 90 that recipe diverges; docs/vae.md). The paper reports MEVA at 90 only. The "window" column is the model.seqlen each row ran with.
stage: eval
seeds: [0, 1, 2]
metrics:
  - {id: mpjpe, label: MPJPE, unit: mm}
  - {id: pa_mpjpe, label: PA-MPJPE, unit: mm}
  - {id: accel_error, label: ACC-ERR, unit: mm/frame²}
datasets:
  - id: 3dpw
    paper: 3DPW
    ours: {synthetic: wild, vibe_db: 3dpw}
config_columns:
  window: model.seqlen
rows:
  - id: vibe_16
    label: VIBE (w/o H3.6M SMPL) + 16 frames
    overrides: ["+ablation=vibe"]
    paper:
      3DPW: {mpjpe: 91.9, pa_mpjpe: 57.6, accel_error: 25.4}
  - id: vibe_90
    label: VIBE (w/o H3.6M SMPL) + 90 frames
    overrides: ["+ablation=vibe_90"]
    paper:
      3DPW: {mpjpe: 88.1, pa_mpjpe: 56.6, accel_error: 21.2}
  - id: meva_16
    label: MEVA (w/o H3.6M SMPL) + 16 frames
    overrides: ["+ablation=window_16"]
    in_paper: false
  - id: meva_30
    label: MEVA (w/o H3.6M SMPL) + 30 frames
    overrides: ["+ablation=window_30"]
    in_paper: false
  - id: meva_90
    label: MEVA (w/o H3.6M SMPL) + 90 frames
    overrides: ["+ablation=window_90"]
    paper:
      3DPW: {mpjpe: 86.9, pa_mpjpe: 54.7, accel_error: 11.6}
