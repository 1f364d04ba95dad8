# 3DPW's own sequence files (meva.video.threedpw; docs/video.md, "video=threedpw"):
# {db_dir}/sequenceFiles/{train,validation,test}/*.pkl (read with a restricted unpickler), one
# sequence per person, camera-frame SMPL labels from the body model (needs body=smpl, and
# body.h36m_regressor_path for the community's common-14 joints), valid = campose_valid.
# 3DPW ships no image features: save your frame-wise backbone's under
# {db_dir}/features/{train,validation,test}/<sequence>_<person>.npy, (T, D) float32.
name: threedpw
db_dir: ${paths.data_dir}/3dpw
# Training windows: 3DPW has no 2D-only part (share 0) and, like VIBE, no extra tail window.
data_2d_ratio: 0.0
tail_window: false
# The crop around the keypoints' box, relative to its side (VIBE's keypoint transform: 1.2).
crop_scale: 1.2
# Per split: the training stride (3DPW 22, reference §4.4) and the SMPL / 3D loss weights.
splits:
  train: {stride: 22, w_smpl: 1.0, w_3d: 1.0}
  val: {stride: 90, w_smpl: 1.0, w_3d: 1.0}
  test: {stride: 90, w_smpl: 1.0, w_3d: 1.0}
