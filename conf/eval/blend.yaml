# Overlapping windows cross-faded linearly across each overlap (no hard cut at the seams).
# python src/run.py eval=blend
defaults:
  - default
  - _self_
stride: null
seam: blend
overlap: 10
