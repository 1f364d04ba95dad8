# @package hydra.launcher
# SLURM through submitit (pip install -e '.[launchers]'), for sweeps on a cluster:
#   python src/run.py -m hydra/launcher=slurm hydra.launcher.partition=gpu +ablation=no_ste,vme_only
# Use trainer=gpu (one GPU per job); for several GPUs per job use trainer=ddp_spawn inside a
# multirun, since plain ddp would re-launch the sweep in each process.
defaults:
  - submitit_slurm
timeout_min: 720
nodes: 1
tasks_per_node: 1
cpus_per_task: 8
gpus_per_node: 1
mem_gb: 64
partition: null
array_parallelism: 16
