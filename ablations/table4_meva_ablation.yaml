# Paper Table 4: ablation of MEVA (MEVA_REFERENCE §8, Appendix B).
# python src/report.py tables=table4_meva_ablation
title: Table 4 — ablation of MEVA
caption: >-
  MEVA with only its coarse VME output (no MRR refinement), MEVA whose VAE decoder is trained
  from scratch with the rest instead of pretrained on motion capture, and MEVA; the last row (not
  in the paper) takes MEVA's motion code from the frozen VAE encoder of per-frame coarse poses.
stage: eval
seeds: [0, 1, 2]
# The same table on real motion (issue #14, experiment=mocap): the simulated benchmark films
# Bandai-Namco + CMU training clips for training and the held-out CMU performers for val / test.
# Built as reports/table4_meva_ablation_mocap.md.
corpora:
  - id: mocap
    label: "real mocap: videos of Bandai-Namco + CMU, held-out CMU performers"
    overrides: [motion=mocap]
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
  - id: vme_only
    label: MEVA-VME only
    overrides: ["+ablation=vme_only"]
    paper:
      3DPW: {mpjpe: 118.1, pa_mpjpe: 73.7, accel_error: 15.4}
  - id: no_pretrained_vae
    label: MEVA-without using pretrained VAE
    overrides: ["+ablation=no_pretrained_vae"]
    paper:
      3DPW: {mpjpe: 95.9, pa_mpjpe: 59.7, accel_error: 14.1}
  - id: meva
    label: MEVA
    overrides: []
    paper:
      3DPW: {mpjpe: 86.9, pa_mpjpe: 54.7, accel_error: 11.6}
  # Not in the paper (issue #20): the motion code is the frozen VAE encoder's μ of per-frame
  # coarse poses instead of E_motion's (docs/models.md); no paper value.
  - id: meva_vae_encoder_code
    label: MEVA, code from the VAE encoder of coarse poses (not in the paper)
    overrides: ["+ablation=vae_encoder_code"]
    in_paper: false
