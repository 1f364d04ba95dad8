"""Motion corpora: the common clip type, the procedural generator, BVH and AMASS readers,
the VAE's augmentations and window sampling."""
