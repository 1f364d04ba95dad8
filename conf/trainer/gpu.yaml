# Lightning Trainer settings for one GPU (the paper's sizes): python src/run.py trainer=gpu
accelerator: gpu
devices: 1
precision: 32-true
log_every_n_steps: 50
