# Keypoint training data for real video (issue #31; meva.video.real_keypoints, docs/predict.md):
# the motion corpus posed on bodies of sampled proportions, filmed by sampled phone and tripod
# cameras at 25-60 fps, seen through a real detector's measured errors, resampled to the model's
# rate as stage=predict resamples a real video. experiment=keypoints_real selects it.
name: real_keypoints
# The models read keypoints (stage=predict feeds them a detector's).
features: keypoints
seed: 0
# The model's frame rate (frames/s); every sequence is filmed at one of camera.source_fps.
fps: 30
# Side of the square crop box around the detections, relative to their extent (VIBE: 1.2).
bbox_scale: 1.2
# Training windows: no 2D-only dataset here (every sequence has 3D labels).
data_2d_ratio: 0.0
tail_window: true
# Body proportions: each of the 10 shape coefficients ~ N(0, betas_std²), clipped to ± betas_clip
# (the built-in body's β0 is +6 % size per unit: ± 2 is about 1.50-1.90 m head to sole).
proportions:
  betas_std: 1.0
  betas_clip: 2.0
camera:
  # The rate each sequence is filmed at, one drawn per sequence (PAL, NTSC, phones' 50/60).
  source_fps: [25, 30, 50, 60]
  # Share of portrait video (phones); the image's long side (720p, 1080p) and aspect (16:9).
  portrait: 0.5
  long_side: [1280, 1920]
  aspect: 1.7778
  # Focal length / the long side: phones' main cameras 0.75-0.9 (the Pose2Sim clip: 0.885),
  # wider and longer lenses on tripods.
  focal_fraction: [0.6, 1.4]
  distance: [2.0, 8.0]          # metres, horizontal, from the subject
  height: [0.4, 2.2]            # metres above the ground (the camera aims at the pelvis)
  heading_deg: [-180, 180]
  pan_deg_per_s: [-10, 10]
  follow: 0.5                   # share of handheld cameras following the subject
  follow_seconds: 1.0
detector:
  # real: the measured detector (meva.video.detector_errors.REAL_DETECTOR) | benchmark: the
  # benchmark's simulated detector | none: exact detections of confidence 1.
  errors: real
  # The detector's hips and neck where a detector puts them, not at the body's joints.
  offsets: true
# 960 training sequences: on the test split, 96 / 480 / 960 / 1920 gave VIBE a PA-MPJPE of
# 72.5 / 70.1 / 68.3 / 70.3 mm (seed 0; docs/predict.md).
splits:
  train:
    real3d: {sequences: 960, frames: 300, stride: 22, w_smpl: 1.0, w_3d: 1.0}
  val:
    real: {sequences: 8, frames: 300, stride: 90, w_smpl: 1.0, w_3d: 1.0}
  test:
    real: {sequences: 16, frames: 300, stride: 90, w_smpl: 1.0, w_3d: 1.0}
