# @package hydra.launcher
# SLURM through submitit (pip install -e '.[launchers]'), for sweeps on a cluster:
#   python src/run.py -m hydra/launcher=slurm hydra.launcher.partition=gpu +ablation=no_ste,vme_only
# Use trainer=gpu (one GPU per job); for several GPUs per job use trainer=ddp_spawn inside a
# multirun, since plain ddp would re-launch the sweep in each process.
# The jobs run this checkout's interpreter (submitit starts sys.executable, the venv's python: no
# activation line needed) from the submitting folder, so the checkout, the run store and the
# report's ledger_dir must be on a filesystem the nodes share. On a CPU-only cluster:
#   hydra.launcher.gpus_per_node=null hydra.launcher.cpus_per_task=2 hydra.launcher.mem_gb=4
# (tests/benchmarks/slurm_single_node.sh runs such a sweep on a real single-node SLURM).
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
# torch's threads = the cores SLURM gave the job (not every core of the node), as the
# local_parallel launcher does on this machine (SLURM sets SLURM_CPUS_PER_TASK from cpus_per_task;
# no braces: Hydra resolves this list twice, an escaped `\${...}` would not survive).
setup:
  - export OMP_NUM_THREADS=$SLURM_CPUS_PER_TASK MKL_NUM_THREADS=$SLURM_CPUS_PER_TASK
