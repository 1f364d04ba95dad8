# The paper's protocol (supp. §3.1): non-overlapping windows (the last one end-aligned, every
# frame scored once). python src/run.py eval=paper
defaults:
  - default
  - _self_
seam: none
overlap: 0
