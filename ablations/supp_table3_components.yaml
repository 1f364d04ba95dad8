# Paper supplementary Table 3: MEVA's components (MEVA_REFERENCE §8, Appendix B).
# python src/report.py tables=supp_table3_components
title: Supplementary Table 3 — components of MEVA
caption: >-
  MEVA without the spatio-temporal encoder (E_motion and MRR read the raw per-frame features),
  without the motion residual regressor (the coarse VME pose is the output), and MEVA.
stage: eval
seeds: [0, 1, 2]
metrics:
  - {id: mpjpe, label: MPJPE, unit: mm}
  - {id: pa_mpjpe, label: PA-MPJPE, unit: mm}
  - {id: accel_error, label: ACC-ERR, unit: mm/frame²}
# Not in the paper: the within-window motion (meva.evaluation.motion; issue #20), in the notes.
note_metrics:
  - {id: vme_motion_error, label: VME motion err, unit: mm}
  - {id: motion_error, label: MRR motion err, unit: mm}
  - {id: gt_motion, label: GT motion, unit: mm}
datasets:
  - id: 3dpw
    paper: 3DPW
    ours: {synthetic: wild, vibe_db: 3dpw}
rows:
  - id: no_ste
    label: MEVA w/o STE
    overrides: ["+ablation=no_ste"]
    paper:
      3DPW: {mpjpe: 89.7, pa_mpjpe: 55.4, accel_error: 29.0}
  - id: no_mrr
    label: MEVA w/o MRR
    overrides: ["+ablation=vme_only"]
    paper:
      3DPW: {mpjpe: 118.1, pa_mpjpe: 73.7, accel_error: 15.4}
  - id: meva
    label: MEVA
    overrides: []
    paper:
      3DPW: {mpjpe: 86.9, pa_mpjpe: 54.7, accel_error: 11.6}
