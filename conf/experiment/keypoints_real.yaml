# @package _global_
# Keypoint models for real video (issue #31): the quickstart's sizes and budget, trained on real
# motion (Bandai-Namco + CMU) filmed as real video is (conf/video/real_keypoints.yaml). The
# models stage=predict uses on OpenPose JSON or an MP4:
#   python src/run.py experiment=keypoints_real                      # MEVA
#   python src/run.py experiment=keypoints_real +ablation=vibe       # VIBE
#   python src/run.py experiment=keypoints_real stage=predict predict.input=path/to/json_folder
defaults:
  - quickstart
  - override /motion: mocap
  - override /video: real_keypoints
  - _self_
