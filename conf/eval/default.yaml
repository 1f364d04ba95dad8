# The evaluation protocol: every key is a field of meva.evaluation.protocol.Protocol (build it
# with Protocol.from_mapping(cfg.eval)); its card() is printed with every table.
# Metrics follow the original code's evaluation (eval_meva.py, MEVA_REFERENCE §5-6), with
# PA-MPJPE in the correct direction (prediction aligned onto the ground truth). The windows are
# fair across window lengths (issue #15, docs/evaluation.md "Seams"): every model runs over the
# same stride of 8 frames (overlap = window - 8, cut mid-overlap), so a seam falls every 8 frames
# whatever the window and ACC-ERR does not favour long windows (with the originals' fixed O = 10,
# eval=overlap10, a 16-frame window puts 32 % of its acceleration terms across a seam, a 90-frame
# one 2 %).
# Joint set: common14 | smpl24 | h36m17.
joint_set: common14
# Root subtracted before MPJPE / accel / vel: hips_midpoint (common-14 joints 2, 3) | a joint
# index (0 for smpl24 / h36m17) | none.
pelvis: hips_midpoint
# Long sequences: the model's own window; overlap O (even for cut; null with a stride); seam:
# none | cut | blend | complete (VIBE's evaluator: non-overlapping, whole windows only, the tail
# unscored).
window: ${model.seqlen}
overlap: null
seam: cut
# A stride shared by every model instead of the overlap (O = window - stride), or null.
stride: 8
# explicit (the keys above) | vibe | meva: that original code's own overlap and seam (eval=paper).
scheme: explicit
# Exclude frames whose `valid` is false (and acceleration / velocity terms touching them).
use_valid_mask: true
fps: 30.0
# mm/frame^2 (the community convention, velocity in mm/frame) | mm/s^2 (x fps^2, velocity x fps).
accel_units: mm/frame^2
# Rotation post-filter before forward kinematics: none | average (the paper) |
# causal_slerp (the original code; ratio) | one_euro (min_cutoff, beta, d_cutoff, fps).
post_filter: none
post_filter_params: {}
