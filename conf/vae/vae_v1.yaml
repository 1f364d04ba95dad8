# VAErec (MEVA_REFERENCE §1.3, config vae_rec_1 / train_vae): the decoder starts from the
# window's own first frame. The paper's recipe; vae_rec_1 also had no time reversal (add
# augment.time_reverse_prob=0 to match it exactly). python src/run.py stage=vae vae=vae_v1
defaults:
  - vae_v2
  - _self_
name: vae_v1
model:
  initial_frame: given
optim:
  lr: 3.0e-4
train:
  batch_size: 400
