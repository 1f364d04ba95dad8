# A folder of BVH mocap files retargeted to SMPL-24 (meva.motion.retarget); default: the CMU
# clips of the shared data folder. Converted clips are cached under ${paths.cache_dir}/bvh.
# python src/run.py motion=bvh motion.root=/path/to/bvh_folder
name: bvh
root: ${paths.data_dir}/cmu_mocap
pattern: "**/*.bvh"
# Conventions JSON (layout of smpl_joint_map.json); null = the nearest smpl_joint_map.json in
# each file's folder or a parent folder.
mapping_file: null
# Force one convention of the mapping file (daz, mb, max3ds, asf, …); null = detected per file.
convention: null
# Output frame rate; null keeps the mocap rate (needed by augment.rate_method=stride).
fps: 30
# Leading frames to drop; null = detect the calibration T-pose and its blend-out.
skip_frames: null
# Train/val/test by CMU subject (the number before the underscore): explicit lists, or
# by: hash (sha256 of "salt:subject" against val_fraction / test_fraction).
split:
  by: subjects
  train: null  # null = every subject not in val or test
  val: [12]
  test: [16]
  val_fraction: 0.15
  test_fraction: 0.15
  salt: meva
