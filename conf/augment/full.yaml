# The paper's full VAE augmentation (FR + LR + RR, + time reversal); lands with the motion issue.
name: full
