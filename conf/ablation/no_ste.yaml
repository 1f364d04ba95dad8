# @package _global_
# MEVA without the spatio-temporal encoder: E_motion and MRR read the raw features.
# python src/run.py +ablation=no_ste
model:
  use_ste: false
tags: [ablation, no_ste]
