# Paper supplementary Table 1: average filtering (MEVA_REFERENCE §7 item 14, §8, Appendix B).
# python src/report.py tables=supp_table1_average_filter
title: Supplementary Table 1 — average filtering
caption: >-
  VIBE and MEVA with and without the paper's average filter on the predicted rotations
  (q_t ← slerp(q_t, q_{t+1}, 0.5)), applied at evaluation: the filtered rows reuse the trained
  models (only the eval stage runs again).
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
rows:
  - id: vibe
    label: VIBE (w/o H3.6M SMPL)
    overrides: ["+ablation=vibe"]
    paper:
      3DPW: {mpjpe: 91.9, pa_mpjpe: 57.6, accel_error: 25.4}
  - id: vibe_filter
    label: VIBE (w/o H3.6M SMPL) + Average Filtering
    overrides: ["+ablation=[vibe,slerp_filter]"]
    paper:
      3DPW: {mpjpe: 91.6, pa_mpjpe: 57.8, accel_error: 13.5}
  - id: meva
    label: MEVA (w/o H3.6M SMPL)
    overrides: []
    paper:
      3DPW: {mpjpe: 86.9, pa_mpjpe: 54.7, accel_error: 11.6}
  - id: meva_filter
    label: MEVA (w/o H3.6M SMPL) + Average Filtering
    overrides: ["+ablation=slerp_filter"]
    paper:
      3DPW: {mpjpe: 87.6, pa_mpjpe: 55.5, accel_error: 8.2}
