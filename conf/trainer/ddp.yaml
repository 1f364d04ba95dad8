# Multi-GPU (or multi-process CPU) training with Lightning's plain DDP strategy:
#   python src/run.py trainer=ddp trainer.devices=4
#   python src/run.py trainer=ddp trainer.devices=2 trainer.accelerator=cpu   # two CPU processes
# At rank 0's first fit, Lightning re-launches `python src/run.py ...` once per extra device
# (LOCAL_RANK=1, ...). Those followers train the same stages in rank 0's artifact folders but
# take no lock and write nothing in the run store (docs/store.md, "Multi-process training").
# Inside a Hydra multirun (-m) the re-launched command line is the whole sweep, so use
# trainer=ddp_spawn there: it starts its workers inside each job.
accelerator: auto
devices: 2
strategy: ddp
log_every_n_steps: 50
