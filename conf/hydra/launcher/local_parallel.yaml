# @package hydra.launcher
# Several runs of a sweep at once on this machine, through joblib (pip install -e '.[launchers]'):
#   python src/run.py -m hydra/launcher=local_parallel +ablation=no_ste,vme_only
# Each job trains on the CPU. joblib's loky workers start with OMP_NUM_THREADS = cores // n_jobs
# (checked: 1 in each job with n_jobs 2 on 2 cores, so torch uses one thread per job and the jobs
# do not oversubscribe the cores); set n_jobs to the number of cores to give each job one.
defaults:
  - joblib
n_jobs: 2
