# The original code's windows for every model (eval_meva.py, MEVA_REFERENCE §5.1-5.2): the
# model's W, a fixed overlap of 10, cut mid-overlap. Seams then come every W - 10 frames, so
# ACC-ERR favours long windows (32 % of a 16-frame window's acceleration terms cross a seam, 2 %
# of a 90-frame one's); the default protocol runs every model over one stride instead.
# python src/run.py eval=overlap10
defaults:
  - default
  - _self_
stride: null
overlap: 10
seam: cut
