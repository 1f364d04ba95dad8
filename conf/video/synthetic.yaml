# The simulated video benchmark (meva.video.synthetic; docs/video.md): clips of the motion corpus
# filmed by a simulated camera, with per-frame features from a frozen random backbone.
# Sizes here are the quickstart's; experiment=paper sets feature_dim 2048 and more sequences.
name: synthetic
# Seeds every camera, noise, occlusion and appearance draw (subjects come from the motion corpus).
seed: 0
fps: 30
# D, the per-frame feature dimension (2048 in the paper, SPIN's ResNet-50).
feature_dim: 256
# The width the feature noise below is given at: at D features its stds are scaled by
# sqrt(D / noise_reference_dim), so one calibration serves D = 256 and 2048
# (reports/benchmark_calibration.md).
noise_reference_dim: 256
# Std of the shape coefficients drawn per subject when a clip has no betas of its own.
betas_std: 1.0
# Side of the square crop box around the keypoints, relative to their extent (VIBE: 1.2).
bbox_scale: 1.2
# Training windows (their length is the model's, model.seqlen): the 2D share of each batch
# (paper 0.6: 19 of 32) and whether an extra end-aligned window covers the tail frames a regular
# stride leaves out.
data_2d_ratio: 0.6
tail_window: true

# The frozen backbone: a fixed random tanh MLP (pose 6D + keypoints + appearance → D features).
backbone:
  seed: 1234
  hidden_dim: 1024
  num_layers: 2
  appearance_dim: 32
  # Std of the keypoints' contribution to the first pre-activation, relative to the pose's 1.
  keypoint_weight: 0.5

# How each family of videos is filmed and corrupted.
flavours:
  # In the wild (the 3DPW stand-in): a handheld camera trailing the subject and slowly orbiting.
  wild:
    camera:
      distance: [2.5, 5.0]        # metres, horizontal, from the (smoothed) subject
      height: [0.8, 1.9]          # metres above the ground
      heading_deg: [-180, 180]    # viewpoint about the vertical, 0 = camera on the +Z side
      pan_deg_per_s: [-15, 15]    # orbit rate
      follow: true
      follow_seconds: 1.0         # lag of the camera operator (exponential smoothing)
      focal_px: 1500
      image_size: [1080, 1920]    # width, height (portrait phone video)
    # Calibrated so a frame-wise baseline errs like SPIN on 3DPW (MPJPE / PA-MPJPE / ACC-ERR
    # 96.9 / 59.2 / 29.8; tests/benchmarks/calibrate_video.py, reports/benchmark_calibration.md).
    noise:
      pose: 0.02                  # std on the 6D pose evidence, per frame
      keypoints: 0.004            # std on the crop-normalised keypoint evidence, per frame
      feature: 0.02               # std added to each feature, per frame (at noise_reference_dim)
      detector: 0.02              # std on the keypoint labels of 2D-only sequences
      # Temporally correlated part beside the white one, per channel (AR(1), docs/video.md):
      # std `amplitude` (0 = off, nothing drawn) and correlation time `frames` τ (lag-k
      # autocorrelation exp(-k/τ)): the errors of a frame-wise model that persist for many frames.
      correlated:
        pose: {amplitude: 0.03, frames: 15}
        keypoints: {amplitude: 0.05, frames: 15}
        feature: {amplitude: 0.02, frames: 15}
    occlusion:
      rate: [0.1, 0.3]            # fraction of frames occluded, drawn per sequence
      segment_frames: [10, 45]    # length of one occlusion segment
      strength: 1.0               # 1 = the occluded limb's evidence is replaced entirely
    appearance_strength: 0.35     # std of the per-sequence appearance code's contribution
  # In the studio (the H36M / MPI-INF-3DHP stand-in): fixed cameras, mild corruption.
  studio:
    camera:
      distance: [3.5, 5.5]
      height: [1.0, 2.0]
      heading_deg: [-180, 180]
      pan_deg_per_s: [0, 0]
      follow: false
      follow_seconds: 1.0
      focal_px: 1150
      image_size: [1000, 1000]
    # Calibrated to SPIN on H3.6M (PA-MPJPE 41.1).
    noise:
      pose: 0.015
      keypoints: 0.003
      feature: 0.015
      detector: 0.01
      correlated:
        pose: {amplitude: 0.015, frames: 15}
        keypoints: {amplitude: 0.025, frames: 15}
        feature: {amplitude: 0.01, frames: 15}
    occlusion:
      rate: [0.0, 0.05]
      segment_frames: [5, 20]
      strength: 1.0
    appearance_strength: 0.3

# The datasets of each split. Each films `sequences` clips of the split's motion (held-out
# subjects for val/test) for up to `frames` frames; `kind` 3d has every label, 2d keypoints only;
# `stride` cuts training windows (reference §4.4); w_smpl / w_3d weight the SMPL and 3D losses.
splits:
  train:
    wild3d: {flavour: wild, kind: 3d, sequences: 24, frames: 300, stride: 22, w_smpl: 1.0, w_3d: 1.0}
    studio3d: {flavour: studio, kind: 3d, sequences: 24, frames: 300, stride: 45, w_smpl: 0.0, w_3d: 1.0}
    wild2d: {flavour: wild, kind: 2d, sequences: 40, frames: 300, stride: 22, w_smpl: 0.0, w_3d: 0.0}
  val:
    wild: {flavour: wild, kind: 3d, sequences: 8, frames: 300, stride: 90, w_smpl: 1.0, w_3d: 1.0}
    studio: {flavour: studio, kind: 3d, sequences: 8, frames: 300, stride: 90, w_smpl: 1.0, w_3d: 1.0}
  test:
    wild: {flavour: wild, kind: 3d, sequences: 16, frames: 300, stride: 90, w_smpl: 1.0, w_3d: 1.0}
    studio: {flavour: studio, kind: 3d, sequences: 16, frames: 300, stride: 90, w_smpl: 1.0, w_3d: 1.0}
