# Procedural human motion (meva.motion.synthetic); the generator lands with the motion issue.
name: synthetic
seed: 0
