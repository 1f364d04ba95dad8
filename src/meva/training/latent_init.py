"""``model.latent_init: vae_mu`` (not in the paper, issue #20): start E_motion on the VAE's μ.

E_motion ends in a linear layer with PyTorch's default initialisation and a mean over time, so at
the start of training its codes all sit near one point, with about a tenth of the spread of the
VAE's μ (docs/models.md, "Does the VME decode motion?"); Adam grows a weight by at most about the
learning rate per step, so the quickstart budget spends most of its steps just scaling the code
up. :func:`init_code_affine` instead sets MEVA's fixed per-dimension affine map on the code
(:meth:`meva.models.meva.MEVA.set_code_affine`) so that, before the first step, the codes of the
training windows have exactly the per-dimension mean and standard deviation of the frozen VAE
encoder's μ of the same windows (their ground-truth poses): scale = std(μ) / std(E), shift =
mean(μ) − scale · mean(E). Windows: non-overlapping ``seqlen``-frame windows of the training
sequences whose every frame has SMPL labels (``w_smpl`` > 0).
"""

from __future__ import annotations

import logging
from collections.abc import Mapping

import numpy as np
import torch

from meva.geometry.rotations import aa_to_rot6d
from meva.models.meva import MEVA
from meva.video.dataset import VideoDatasetPart

__all__ = ["init_code_affine", "labelled_training_windows"]

log = logging.getLogger(__name__)

_MIN_STD = 1e-6  # a code dimension that does not vary keeps scale 1


def labelled_training_windows(
    parts: Mapping[str, VideoDatasetPart], seqlen: int, max_windows: int = 512
) -> tuple[torch.Tensor, torch.Tensor]:
    """Features (N, seqlen, D) and ground-truth 6D poses (N, seqlen, 144) of the non-overlapping
    windows of ``parts`` whose every frame has SMPL labels (at most ``max_windows``, evenly
    spaced)."""
    features, poses = [], []
    for part in parts.values():
        for seq in part.sequences:
            if seq.pose is None:
                continue
            for start in range(0, seq.num_frames - seqlen + 1, seqlen):
                cut = slice(start, start + seqlen)
                if np.all(seq.w_smpl[cut] > 0):
                    features.append(np.asarray(seq.features[cut], dtype=np.float32))
                    poses.append(np.asarray(seq.pose[cut], dtype=np.float32))
    if len(poses) < 2:
        raise ValueError(
            f"model.latent_init=vae_mu needs at least two {seqlen}-frame training windows with "
            f"SMPL labels in every frame; the training split has {len(poses)}"
        )
    keep = np.unique(np.linspace(0, len(poses) - 1, min(max_windows, len(poses))).round())
    keep = keep.astype(np.int64)
    feats = torch.from_numpy(np.stack([features[i] for i in keep]))
    aa = torch.from_numpy(np.stack([poses[i] for i in keep]))
    rot6d = aa_to_rot6d(aa.reshape(*aa.shape[:2], -1, 3)).flatten(2)
    return feats, rot6d


@torch.no_grad()
def init_code_affine(model: MEVA, parts: Mapping[str, VideoDatasetPart]) -> dict[str, float]:
    """Set ``model``'s code affine map from the training windows (module docstring); returns the
    spreads before and after (mean over dimensions) for the log."""
    if not model.code_affine:
        raise ValueError("init_code_affine: the model was built without code_affine")
    features, rot6d = labelled_training_windows(parts, model.seqlen)
    was_training = model.training
    model.eval()
    try:
        mu = model.vae.encode(rot6d)[0]
        step = model.ste(features) if model.ste is not None else features
        raw = model.motion_encoder(step)
    finally:
        model.train(was_training)
    raw_std = raw.std(0).clamp_min(_MIN_STD)
    scale = torch.where(raw.std(0) > _MIN_STD, mu.std(0) / raw_std, torch.ones_like(raw_std))
    shift = mu.mean(0) - scale * raw.mean(0)
    model.set_code_affine(shift, scale)
    stats = {"windows": float(len(mu)), "raw_spread": float(raw.std(0).mean()),
             "mu_spread": float(mu.std(0).mean()), "mean_scale": float(scale.mean())}  # fmt: skip
    log.info("E_motion's code starts on the VAE's μ <model.latent_init=vae_mu>: %d training "
             "windows, spread %.3f → %.3f (mean scale %.1f)", len(mu), stats["raw_spread"],
             stats["mu_spread"], stats["mean_scale"])  # fmt: skip
    return stats
