# AMASS SMPL-H npz files (meva.motion.amass): poses (T, 156) → SMPL-24, trans, betas (first 10),
# mocap_framerate → fps. A folder is a corpus; each subject folder is one split unit.
# python src/run.py motion=amass motion.root=/path/to/amass
name: amass
root: ${paths.data_dir}/amass
pattern: "**/*.npz"
# Output frame rate; null keeps mocap_framerate (needed by augment.rate_method=stride).
fps: 30
# AMASS's world is Z-up; turn it to meva's Y-up.
z_up: true
# Subjects are folders relative to root (e.g. CMU/01). Hash split by default; explicit lists
# with by: subjects.
split:
  by: hash
  train: null
  val: null
  test: null
  val_fraction: 0.1
  test_fraction: 0.1
  salt: meva
