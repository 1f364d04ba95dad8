"""Exports of predictions: the per-person ``.npz`` and VIBE-layout pickle, BVH, previews, and
``stage=predict``, which runs a trained video model on a user's sequence and writes them."""
