# VIBE-format preprocessed databases (meva.video.vibe_db; docs/video.md):
# {db_dir}/{dataset}_{db_split}_db.pt, joblib files read with a restricted unpickler.
name: vibe_db
db_dir: ${paths.data_dir}/vibe_db
# Training windows (their length is the model's, model.seqlen): the 2D share of each batch
# (paper: 0.6, i.e. 19 of 32) and whether an extra end-aligned window covers the tail frames
# (false = VIBE, which drops them).
data_2d_ratio: 0.6
tail_window: false
# The crop around each database bbox, relative to its size (VIBE's keypoint transform: 1.2).
crop_scale: 1.2
# Fill common-14 joints missing from the ground-truth part from their OpenPose counterparts.
openpose_fallback: true
# Memory-map large arrays of uncompressed databases instead of reading them into RAM.
mmap: true
# true = select the checkpoint on MPI-INF-3DHP's *test* database, as the released VIBE and MEVA
# do (the `val_on_test` entry replaces splits.val): the test data then chooses the model, and
# every report row made with it is flagged "selected on test". A splits.val entry with
# db_split: test is refused unless this is true.
select_on_test: false
val_on_test:
  mpii3d: {db_split: test, stride: 90, w_smpl: 0.0, w_3d: 1.0, valid_key: null}
# Per split, the databases to read (MEVA's released train_meva_2, reference §4.4): strides
# 3DPW 22, MPI-INF-3DHP 90, H36M 45, InstaVariety 90, PennAction 22; w_smpl / w_3d weight the
# SMPL and 3D losses (H36M w_smpl 0 = the paper's "without H36M SMPL"; a has_smpl key in the
# database multiplies w_smpl); valid_key names the evaluation mask (null: every frame counts).
splits:
  train:
    insta: {db_split: train, stride: 90, w_smpl: 0.0, w_3d: 0.0, valid_key: null}
    pennaction: {db_split: train, stride: 22, w_smpl: 0.0, w_3d: 0.0, valid_key: null}
    3dpw: {db_split: train, stride: 22, w_smpl: 1.0, w_3d: 1.0, valid_key: null}
    mpii3d: {db_split: train, stride: 90, w_smpl: 0.0, w_3d: 1.0, valid_key: null}
    h36m: {db_split: train, stride: 45, w_smpl: 0.0, w_3d: 1.0, valid_key: null}
  # Checkpoint selection on a database that is not a test set: 3DPW's validation sequences
  # (3dpw_val_db.pt, VIBE's threedpw_utils builds it beside train and test).
  val:
    3dpw: {db_split: val, stride: 90, w_smpl: 1.0, w_3d: 1.0, valid_key: valid}
  test:
    3dpw: {db_split: test, stride: 90, w_smpl: 1.0, w_3d: 1.0, valid_key: valid}
    mpii3d: {db_split: test, stride: 90, w_smpl: 0.0, w_3d: 1.0, valid_key: null}
    h36m: {db_split: test, stride: 90, w_smpl: 0.0, w_3d: 1.0, valid_key: null}
