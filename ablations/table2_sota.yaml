# Paper Table 2: comparison with the state of the art (MEVA_REFERENCE §6.5, Appendix B).
# python src/report.py tables=table2_sota
title: Table 2 — comparison with the state of the art
caption: >-
  MEVA and the retrained VIBE baseline, both without H3.6M SMPL labels (the fair comparison), on
  the test sets; the other rows are the paper's citations, shown as reported. On the built-in
  benchmark the in-the-wild test set stands in for 3DPW and the studio test set for H3.6M; it has
  no stand-in for MPI-INF-3DHP (with video=vibe_db the real test databases are used).
stage: eval
seeds: [0, 1, 2]
# The same table on real motion (issue #14, experiment=mocap): the simulated benchmark films
# Bandai-Namco + CMU training clips for training and the held-out CMU performers for val / test.
# Built as reports/table2_sota_mocap.md.
corpora:
  - id: mocap
    label: "real mocap: videos of Bandai-Namco + CMU, held-out CMU performers"
    overrides: [motion=mocap]
metrics:
  - {id: mpjpe, label: MPJPE, unit: mm}
  - {id: pa_mpjpe, label: PA-MPJPE, unit: mm}
  - {id: accel_error, label: ACC-ERR, unit: mm/frame²}
datasets:
  - id: 3dpw
    paper: 3DPW
    ours: {synthetic: wild, vibe_db: 3dpw}
  - id: mpi_inf_3dhp
    paper: MPI-INF-3DHP
    ours: {vibe_db: mpii3d}
    note: the built-in benchmark has no MPI-INF-3DHP stand-in
  - id: h36m
    paper: H3.6M
    ours: {synthetic: studio, vibe_db: h36m}
rows:
  - id: hmr
    label: HMR (w/ H3.6M SMPL)
    reported_only: true
    paper:
      3DPW: {mpjpe: 130.0, pa_mpjpe: 76.7, accel_error: 37.4}
      MPI-INF-3DHP: {mpjpe: 124.2, pa_mpjpe: 89.8, accel_error: null}
      H3.6M: {mpjpe: 88.0, pa_mpjpe: 56.8, accel_error: null}
  - id: hmmr
    label: HMMR (w/ H3.6M SMPL)
    reported_only: true
    paper:
      3DPW: {mpjpe: 116.5, pa_mpjpe: 72.6, accel_error: 15.2}
      MPI-INF-3DHP: {mpjpe: null, pa_mpjpe: null, accel_error: null}
      H3.6M: {mpjpe: null, pa_mpjpe: 56.9, accel_error: null}
  - id: spin
    label: SPIN (w/ H3.6M SMPL)
    reported_only: true
    paper:
      3DPW: {mpjpe: 96.9, pa_mpjpe: 59.2, accel_error: 29.8}
      MPI-INF-3DHP: {mpjpe: 105.2, pa_mpjpe: 67.5, accel_error: null}
      H3.6M: {mpjpe: null, pa_mpjpe: 41.1, accel_error: null}
  - id: sun
    label: Sun et al. (w/ H3.6M SMPL)
    reported_only: true
    paper:
      3DPW: {mpjpe: null, pa_mpjpe: 69.5, accel_error: null}
      MPI-INF-3DHP: {mpjpe: null, pa_mpjpe: null, accel_error: null}
      H3.6M: {mpjpe: 59.1, pa_mpjpe: 42.4, accel_error: null}
  - id: vibe_h36m_smpl
    label: VIBE (w/ H3.6M SMPL)
    reported_only: true
    paper:
      3DPW: {mpjpe: 82.9, pa_mpjpe: 51.9, accel_error: 23.4}
      MPI-INF-3DHP: {mpjpe: 96.6, pa_mpjpe: 64.6, accel_error: 31.2}
      H3.6M: {mpjpe: 65.6, pa_mpjpe: 41.4, accel_error: 27.3}
  - id: vibe
    label: VIBE (w/o H3.6M SMPL)
    overrides: ["+ablation=vibe"]
    paper:
      3DPW: {mpjpe: 91.9, pa_mpjpe: 57.6, accel_error: 25.4}
      MPI-INF-3DHP: {mpjpe: 103.9, pa_mpjpe: 68.9, accel_error: 27.3}
      H3.6M: {mpjpe: 78.0, pa_mpjpe: 53.3, accel_error: 27.3}
  - id: meva
    label: MEVA (w/o H3.6M SMPL)
    overrides: []
    paper:
      3DPW: {mpjpe: 86.9, pa_mpjpe: 54.7, accel_error: 11.6}
      MPI-INF-3DHP: {mpjpe: 96.4, pa_mpjpe: 65.4, accel_error: 11.1}
      H3.6M: {mpjpe: 76.0, pa_mpjpe: 53.2, accel_error: 15.3}
  # Our own rows (issue #18): the same models reading the benchmark's detector-like 2D keypoints
  # instead of the backbone's image features (meva.video.keypoint_features, docs/predict.md).
  - id: vibe_keypoints
    label: VIBE on 2D keypoints (ours)
    in_paper: false
    overrides: ["+ablation=vibe", "+video.features=keypoints"]
  - id: meva_keypoints
    label: MEVA on 2D keypoints (ours)
    in_paper: false
    overrides: ["+video.features=keypoints"]
  # The authors' released checkpoints (issue #30, docs/models.md "Released checkpoints"), run by
  # the project's networks under this protocol: put the files in ${paths.data_dir}/released/ and
  # build the report on the community's data (video=vibe_db body=smpl ...); without the file, or
  # on the built-in benchmark (simulated features, not ResNet-50's), a row reads `no data`.
  # One run each (a released model has no training seed).
  - id: meva_released
    label: MEVA, released checkpoint (meva_3dpw.pth.tar)
    in_paper: false
    released: true
    overrides: [model=meva, "released.checkpoint=${paths.data_dir}/released/meva_3dpw.pth.tar"]
    note: "the paper's MEVA row is this model's (3DPW 86.9 / 54.7 / 11.6); the repository's README gives PA-MPJPE 51.9 on 3DPW, 62.6 on MPI-INF-3DHP, 48.1 on H3.6M"
  - id: vibe_released_wo_3dpw
    label: VIBE, released checkpoint (vibe_model_wo_3dpw.pth.tar)
    in_paper: false
    released: true
    overrides: [model=vibe, "released.checkpoint=${paths.data_dir}/released/vibe_model_wo_3dpw.pth.tar"]
    note: "VIBE's doc/eval.md for this file on 3DPW: MPJPE 93.59, PA-MPJPE 56.56, ACC-ERR 27.99"
  - id: vibe_released_w_3dpw
    label: VIBE, released checkpoint (vibe_model_w_3dpw.pth.tar)
    in_paper: false
    released: true
    overrides: [model=vibe, "released.checkpoint=${paths.data_dir}/released/vibe_model_w_3dpw.pth.tar"]
    note: "trained with 3DPW's training set; the VIBE row MEVA's Table 2 cites (3DPW 82.9 / 51.9 / 23.4) is VIBE's paper's"
