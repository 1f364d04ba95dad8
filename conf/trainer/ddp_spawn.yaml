# DDP with spawned worker processes: safe inside a Hydra multirun (-m), where plain ddp would
# re-launch the sweep. Slower to start than ddp; the model and data must be picklable.
#   python src/run.py -m trainer=ddp_spawn trainer.devices=2 +ablation=no_ste,vme_only
accelerator: auto
devices: 2
strategy: ddp_spawn
log_every_n_steps: 50
