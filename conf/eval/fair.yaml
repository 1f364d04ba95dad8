# Fair across window lengths (issue #15, docs/evaluation.md "Seams"): every model runs over the
# same stride of 8 frames (overlap = window - 8, cut mid-overlap), so a seam falls every 8 frames
# whatever the window and ACC-ERR no longer favours long windows (with eval=default's fixed
# O = 10 a 16-frame window puts 32 % of its acceleration terms across a seam, a 90-frame one 2 %).
# python src/run.py eval=fair
defaults:
  - default
  - _self_
stride: 8
overlap: null
seam: cut
