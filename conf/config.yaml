# Root config of meva. Compose order: _self_ first, so groups and the experiment preset override
# these defaults; `ablation` is deliberately NOT in the defaults list (use `+ablation=NAME`).
defaults:
  - _self_
  - paths: default
  - body: builtin
  - motion: synthetic
  - augment: full
  - video: synthetic
  - vae: vae_v2
  - model: meva
  - eval: default
  - predict: default
  - trainer: quick
  - experiment: quickstart
  - override hydra/job_logging: default

# How far the stage chain vae → video → eval runs: all | vae | video | eval; body (the body
# model demo), plan (print every stage key and status, run nothing) or predict (run the trained
# video model on predict.input; docs/predict.md). See meva.pipeline.
stage: all
seed: 0
# Numeric precision of training, evaluation and inference: auto | fp32 | bf16-mixed. auto =
# bf16-mixed where the hardware runs bf16 products natively (AVX512-BF16 / AMX CPUs, bf16 CUDA
# devices), fp32 elsewhere; the resolved value is in every stage key (docs/precision.md).
precision: auto
# The authors' released checkpoints (docs/models.md, "Released checkpoints"): with `checkpoint`
# (a MEVA or VIBE .pth.tar; the run's model= must be its kind) stage=eval / stage=predict run it
# instead of training; `vae` (a vae_rec_2 .p file) beside a MEVA checkpoint must be its own VAE.
# window: frames, null = the original's (MEVA 90, VIBE 16); model.seqlen and eval.window follow.
released:
  checkpoint: null
  vae: null
  window: null
# Recompute a stage even if its artifact exists in the run store.
force: false
# The results ledger (docs/report.md, "Results ledger"). With ledger_dir set (a folder; relative
# to paths.root_dir), every stage this run computes writes its own record there; `python
# src/report.py run_missing=true` sets it to reports/ledger. force_stale (with ledger_dir)
# recomputes each stage whose latest record there is stale (its source changed since it ran),
# and every stage after it. ledger_arrays: the figure arrays eval runs record, entries
# '<eval key>:<file>:<test set>' (the report sets them for the runs its figures draw; others
# record none).
ledger_dir: null
force_stale: false
ledger_arrays: null
# How `+ablation=window_90` trains its own 90-frame VAE (supp. Table 2's MEVA-90): its
# vae.train.window_curriculum. None here (the paper trains at W = 90 from the first step); a
# size preset whose recipe does not train at W = 90 from scratch sets one (quickstart does).
# Outside `vae`, so that it enters no stage key but window_90's.
long_window_vae:
  window_curriculum: []
task_name: run
tags: []

hydra:
  job:
    chdir: false
  run:
    dir: ${paths.output_dir}/${task_name}/${now:%Y-%m-%d_%H-%M-%S}
  sweep:
    dir: ${paths.output_dir}/${task_name}_multirun/${now:%Y-%m-%d_%H-%M-%S}
    subdir: ${hydra.job.num}
