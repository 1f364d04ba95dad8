# Lightning Trainer settings for one GPU (the paper's sizes): python src/run.py trainer=gpu
accelerator: gpu
devices: 1
log_every_n_steps: 50
