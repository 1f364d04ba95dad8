# @package _global_
# Not in the paper (issue #20): a loss on the coarse VME's within-window motion — its joints about
# their window mean against the ground truth's, on windows with 3D labels in every frame, weight
# w_vme_motion on the squared error in m² (the 3D term's units; docs/models.md).
# python src/run.py +ablation=vme_motion
model:
  loss:
    w_vme_motion: 1000.0
tags: [ablation, vme_motion]
