"""Models: the motion VAE (VAErec / VAErecV2) and, later, the video models (MEVA, VIBE)."""
