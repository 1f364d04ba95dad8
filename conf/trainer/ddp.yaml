# Multi-GPU (or multi-process CPU) training with Lightning's DDP strategy:
#   python src/run.py trainer=ddp trainer.devices=4
# Lightning re-launches `python src/run.py ...` once per extra device; inside a Hydra multirun
# (-m) that would re-run the whole sweep in every process, so use trainer=ddp_spawn there.
accelerator: auto
devices: 2
strategy: ddp
precision: 32-true
log_every_n_steps: 50
