# A folder of BVH mocap files (plain, or compressed .bvh.xz / .bvh.gz / .bvh.bz2: `pattern`
# matches both) retargeted to SMPL-24 (meva.motion.retarget); default: the CMU clips of the
# shared data folder. Converted clips are cached under ${paths.cache_dir}/bvh.
# python src/run.py motion=bvh motion.root=/path/to/bvh_folder
name: bvh
root: ${paths.data_dir}/cmu_mocap
pattern: "**/*.bvh"
# A user's conventions JSON (layout of src/meva/motion/skeleton_conventions.json), tried before
# the built-in conventions (daz, mb, max3ds, asf, bandai); null = the built-ins only.
mapping_file: null
# Force one convention by name (daz, mb, max3ds, asf, bandai, …); null = detected per file.
convention: null
# Output frame rate; null keeps the mocap rate (needed by augment.rate_method=stride).
fps: 30
# Leading frames to drop; null = detect the calibration T-pose and its blend-out.
skip_frames: null
# Processes converting clips on a cold cache (not part of the run key).
workers: 2
# Train/val/test by CMU subject (the number before the underscore): explicit lists, or
# by: hash (sha256 of "salt:subject" against val_fraction / test_fraction). The default holds
# out four subjects of the shared folder's train/ clips, all in its Daz convention: val 8, 13
# (walks, jumps; 15 windows of 30 frames), test 2, 7 (walks, a run, a jump; 14 windows). The two
# dev/ clips (subjects 12, 16) are the only ones in other conventions and retarget with offsets
# (collars, neck) no Daz clip has, so as held-out sets they measured the retargeting, not the
# motion (and gave 4 and 10 windows); they train with the rest. docs/vae.md, "Experiments".
split:
  by: subjects
  train: null  # null = every subject not in val or test
  val: [8, 13]
  test: [2, 7]
  val_fraction: 0.15
  test_fraction: 0.15
  salt: meva
