# @package vae.cotrain
# Co-training on the built-in synthetic corpus (a lever for small real corpora, docs/vae.md):
# its train split (conf/motion/synthetic.yaml's keys) is augmented like `motion`'s and mixed
# into the training windows, `share` of them drawn from it. Held-out evaluation, model
# selection and the PCA reference's fitting windows stay as they are: the held-out splits are
# `motion`'s; the PCA is fitted on the same mixed training windows as the VAE, and the VAE's
# normalisation statistics are taken over every frame of both corpora.
# It is the mechanism of mixed corpora (motion=mocap, meva.motion.corpus.part_weights): one more
# corpus, whose share scales those of `motion`'s corpora by 1 - share.
# Not in the defaults list (runs without co-training keep their run keys); apply it with +:
# python src/run.py stage=vae motion=bvh +cotrain=synthetic
defaults:
  - /motion@corpus: synthetic
  - _self_
name: synthetic
share: 0.5  # fraction of training windows drawn from the co-training corpus
