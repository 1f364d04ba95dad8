# @package _global_
# Real motion end to end (issue #14): experiment=quickstart's sizes and budget, on motion=mocap.
# The motion VAE trains on Bandai-Namco + the CMU training subjects; the simulated video
# benchmark films the same corpus's clips (train: the training corpus; val / test: the held-out
# CMU performers, conf/motion/mocap.yaml), and MEVA / VIBE train and are scored on those videos.
#   python src/run.py experiment=mocap                    # MEVA: VAE, video model, evaluation
#   python src/run.py experiment=mocap +ablation=vibe     # VIBE on the same videos
# It changes the motion corpus only, so the report builds its real-motion tables as
# `motion=mocap` on top of any size preset (the specs' `corpora`). Measured wall times and test
# tables: README.md, "Real motion"; docs/vae.md and docs/video.md.
defaults:
  - quickstart
  - override /motion: mocap
  - _self_
