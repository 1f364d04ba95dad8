# The VIBE baseline: unidirectional GRU encoder + the same regressor from the mean pose, no VAE.
name: vibe
encoder: gru
seqlen: 16
