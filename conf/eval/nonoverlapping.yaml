# The paper's supplement (§3.1): non-overlapping windows of the model's W (the last one
# end-aligned, every frame scored once), as supplementary Fig. 1 shows them.
# python src/run.py eval=nonoverlapping
defaults:
  - default
  - _self_
stride: null
seam: none
overlap: 0
