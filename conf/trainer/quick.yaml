# Lightning Trainer settings for a laptop CPU.
accelerator: cpu
devices: 1
log_every_n_steps: 10
