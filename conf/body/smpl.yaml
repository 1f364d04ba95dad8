# A user's official SMPL model (.pkl as distributed, read with a restricted unpickler, or .npz).
source: file
model_path: ${paths.data_dir}/smpl/SMPL_NEUTRAL.pkl
# Optional: J_regressor_h36m.npy, for H36M-17 and the community's common-14 definition.
h36m_regressor_path: null
