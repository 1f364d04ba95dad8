# The procedurally generated SMPL-format body (no data file needed).
source: builtin
model_path: null
h36m_regressor_path: null
