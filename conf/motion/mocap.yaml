# Real mocap, the paper's AMASS → 3DPW split in miniature: train on all of Bandai-Namco (79 min,
# three actors) plus the CMU training subjects; validate and test on CMU performers it never
# trained on (a different studio, skeleton and actors): motion=bvh's held-out subjects (val 8,
# 13; test 2, 7) and the two dev clips in other conventions (val 12, MotionBuilder; test 16,
# ASF). The corpora mix with stated shares of the training windows (they sum to 1); `splits`
# lists which splits each corpus gives. docs/motion.md, "Corpora".
# python src/run.py stage=vae motion=mocap
defaults:
  - /motion@corpora.bandai.corpus: bandai
  - /motion@corpora.cmu.corpus: bvh
  - _self_
name: mix
corpora:
  bandai:
    share: 0.75
    splits: [train]
    corpus:
      split:  # every Bandai clip trains
        val: []
        test: []
  cmu:
    share: 0.25
    splits: [train, val, test]
    corpus:
      split:
        val: [8, 13, 12]
        test: [2, 7, 16]
