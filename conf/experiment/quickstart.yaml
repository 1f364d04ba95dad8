# @package _global_
# The default experiment: small sizes that run in minutes on a laptop CPU.
body_demo:
  frames: 10000
  seed: 0
