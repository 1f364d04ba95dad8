# @package hydra.launcher
# Several runs of a sweep at once on this machine, through joblib (pip install -e '.[launchers]'):
#   python src/run.py -m hydra/launcher=local_parallel +ablation=no_ste,vme_only
# Each job trains on the CPU; give each a share of the cores with trainer settings if needed.
defaults:
  - joblib
n_jobs: 2
