# Lightning Trainer settings for tests and CI: CPU, quiet, validation only where asked.
accelerator: cpu
devices: 1
enable_progress_bar: false
enable_model_summary: false
num_sanity_val_steps: 0
log_every_n_steps: 1
