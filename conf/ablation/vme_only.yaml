# @package _global_
# MEVA without MRR: the coarse VME pose is the output (paper Table 4 / supp. Table 3).
# python src/run.py +ablation=vme_only
model:
  use_mrr: false
tags: [ablation, vme_only]
