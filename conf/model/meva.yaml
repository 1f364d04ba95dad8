# The MEVA video model (STE, E_motion, VME, MRR); the network lands with the video-model issue.
name: meva
use_ste: true
use_mrr: true
pretrained_vae: true
encoder: bigru
seqlen: 90
