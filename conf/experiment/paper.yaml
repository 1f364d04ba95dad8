# @package _global_
# The paper's sizes (for a GPU): python src/run.py experiment=paper
body_demo:
  frames: 10000
  seed: 0
