# Each original's own evaluation scheme, at the model's window (MEVA_REFERENCE §5): VIBE's
# evaluator runs non-overlapping windows and scores complete windows only (W = 16, the tail and
# sequences shorter than W unscored); MEVA's eval_meva.py runs W = 90, O = 10, cut mid-overlap.
# The card says "VIBE's own scheme" / "MEVA's own scheme". python src/run.py eval=paper
defaults:
  - default
  - _self_
stride: null
scheme: ${model.name}
overlap: null
seam: null
