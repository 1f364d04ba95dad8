"""Training: LightningModules, losses and the stages that train and evaluate models."""
