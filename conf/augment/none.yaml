# No VAE augmentation (paper Table 3, "No Aug").
name: none
