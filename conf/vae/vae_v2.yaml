# VAErecV2, the released motion VAE (predicts its first frame from z); lands with the VAE issue.
name: vae_v2
