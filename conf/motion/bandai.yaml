# The Bandai-Namco-Research-Motiondataset 1 and 2 (../shared/data/bandai_namco: 874 clips,
# 79 min, three professional actors, 30 fps, .bvh.xz; licence CC BY-NC 4.0, docs/motion.md),
# retarget to SMPL-24 with the built-in `bandai` convention. Converted clips are cached under
# ${paths.cache_dir}/bvh.
# python src/run.py stage=vae motion=bandai
name: bvh
root: ${paths.data_dir}/bandai_namco
pattern: "**/*.bvh"  # also matches the .bvh.xz files
mapping_file: null
convention: bandai
fps: 30
skip_frames: null  # the bandai convention has no calibration frames: every frame is kept
# Processes converting clips on a cold cache (not part of the run key).
workers: 2
# No file names the actor, so the split holds out whole styles (every content and take of
# them), the two styles both datasets have besides `normal`: val = `active`, test = `feminine`
# (each 111 clips: 11 of dataset-1, its 10 contents with two takes of walk, and 100 of
# dataset-2, 10 contents × takes 001-010; 652 clips train). Clip names are
# dataset-N_{content}_{style}_{take}; patterns are fnmatch globs on them.
split:
  by: names
  train: null  # null = every clip not in val or test
  val: ["dataset-1_*_active_*", "dataset-2_*_active_*"]
  test: ["dataset-1_*_feminine_*", "dataset-2_*_feminine_*"]
