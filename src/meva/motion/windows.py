"""Training windows for the motion VAE: clips in 6D, sampled W frames at a time.

- :func:`clip_to_rot6d`: a clip's poses as (T, 144) float32, the 24 joints' 6D rotations
  (:mod:`meva.geometry.rotations`, ``[R00, R10, R20, R01, R11, R21]`` per joint).
- :class:`MotionWindows`: a map-style torch Dataset of ``epoch_size`` random windows per epoch.
  As the original loader: a clip is drawn with probability proportional to its number of
  whole windows ``floor(T / W)`` (clips shorter than W cannot be drawn), then a start frame
  uniformly among all valid ones (``0 … T − W``; ``clip_weights`` multiply a clip's share,
  which mixes corpora in a chosen proportion), and optionally the window is reversed in
  time with probability ``time_reverse_prob`` (the original's ``flip_time``: 0.5). Item ``i``
  of epoch ``e`` depends only on (seed, e, i), so results do not depend on worker count or
  order; call :meth:`MotionWindows.set_epoch` each epoch. With ``joint_offset_std`` > 0 (a
  lever, radians) every body joint of a window gets one constant random rotation offset,
  ``R_t' = Δ · R_t`` with ``Δ = exp(ω)``, ``ω ~ N(0, σ² I₃)`` drawn per window and joint (the
  root is left to RR): it imitates another performer's or retargeting's static pose offsets,
  so a VAE trained on a few performers has to encode a window's pose, not recall one.
- :class:`ValidationWindows`: deterministic non-overlapping windows from each clip's start.

Items are dicts: ``rot6d`` (W, 144) float32, ``trans`` (W, 3) float32, ``clip`` (index into the
clip list), ``start`` (first frame), ``reversed`` (bool).
"""

from __future__ import annotations

import logging
from collections.abc import Sequence

import numpy as np
import torch
from scipy.spatial.transform import Rotation
from torch.utils.data import Dataset

from meva.geometry.rotations import aa_to_rot6d
from meva.motion.clip import NUM_JOINTS, MotionClip

log = logging.getLogger(__name__)

__all__ = [
    "MotionWindows",
    "ValidationWindows",
    "clip_to_rot6d",
    "offset_body_joints",
    "whole_windows",
]

ROT6D_DIM = 6 * NUM_JOINTS


def clip_to_rot6d(clip: MotionClip) -> np.ndarray:
    """(T, 144) float32: each frame's 24 joint rotations in 6D, joint-major."""
    aa = torch.as_tensor(clip.poses, dtype=torch.float64)
    return aa_to_rot6d(aa).reshape(clip.num_frames, ROT6D_DIM).to(torch.float32).numpy()


def whole_windows(clips: Sequence[MotionClip], window: int) -> np.ndarray:
    """(N,) number of whole windows ``floor(T / window)`` per clip."""
    if window < 1:
        raise ValueError(f"window: expected a positive number of frames, got {window}")
    return np.array([c.num_frames // window for c in clips], dtype=np.int64)


def _item(
    rot6d: np.ndarray, trans: np.ndarray, clip: int, start: int, window: int, rev: bool
) -> dict:
    r, t = rot6d[start : start + window], trans[start : start + window]
    if rev:
        r, t = r[::-1], t[::-1]
    return {
        "rot6d": torch.from_numpy(np.ascontiguousarray(r)),
        "trans": torch.from_numpy(np.ascontiguousarray(t)),
        "clip": clip,
        "start": start,
        "reversed": rev,
    }


class MotionWindows(Dataset):
    """``epoch_size`` random windows of ``window`` frames per epoch (see the module docstring)."""

    def __init__(
        self,
        clips: Sequence[MotionClip],
        window: int = 90,
        epoch_size: int = 500_000,
        seed: int = 0,
        time_reverse_prob: float = 0.0,
        joint_offset_std: float = 0.0,
        clip_weights: Sequence[float] | None = None,
    ) -> None:
        if epoch_size < 1:
            raise ValueError(f"epoch_size: expected a positive number of windows, got {epoch_size}")
        if not 0.0 <= time_reverse_prob <= 1.0:
            raise ValueError(f"time_reverse_prob: expected a probability, got {time_reverse_prob}")
        if not joint_offset_std >= 0:
            raise ValueError(f"joint_offset_std: expected >= 0 radians, got {joint_offset_std}")
        counts = whole_windows(clips, window)
        short = [c.name for c, n in zip(clips, counts, strict=True) if n == 0]
        if short:
            log.warning(
                "%d of %d clips are shorter than the %d-frame window and are never sampled: %s",
                len(short),
                len(clips),
                window,
                short[:10],
            )
        if counts.sum() == 0:
            raise ValueError(
                f"clips: none of the {len(clips)} clips has {window} frames (the window length)"
            )
        self.window, self.epoch_size, self.seed = window, epoch_size, seed
        self.time_reverse_prob = time_reverse_prob
        self.joint_offset_std = float(joint_offset_std)
        self.epoch = 0
        self.clip_index = np.flatnonzero(counts)
        share = counts.astype(np.float64)
        if clip_weights is not None:
            weights = np.asarray(clip_weights, dtype=np.float64)
            if weights.shape != (len(clips),) or not (weights >= 0).all():
                raise ValueError(
                    f"clip_weights: expected {len(clips)} non-negative weights (one per clip), "
                    f"got shape {weights.shape}"
                )
            share *= weights
            if share.sum() == 0:
                raise ValueError("clip_weights: every clip that has a whole window has weight 0")
        self.cumulative = np.cumsum(share[self.clip_index]) / share.sum()
        self.rot6d = [clip_to_rot6d(clips[i]) for i in self.clip_index]
        self.trans = [clips[i].trans for i in self.clip_index]

    def set_epoch(self, epoch: int) -> None:
        """Select the epoch whose windows ``__getitem__`` returns."""
        self.epoch = int(epoch)

    def __len__(self) -> int:
        return self.epoch_size

    def __getitem__(self, index: int) -> dict:
        if not 0 <= index < self.epoch_size:
            raise IndexError(f"index {index} out of range for an epoch of {self.epoch_size}")
        rng = np.random.default_rng([self.seed, self.epoch, index])
        k = int(np.searchsorted(self.cumulative, rng.random(), side="right"))
        k = min(k, len(self.clip_index) - 1)  # guards the float sum's last bin
        start = int(rng.integers(0, self.rot6d[k].shape[0] - self.window + 1))
        rev = bool(rng.random() < self.time_reverse_prob)
        item = _item(self.rot6d[k], self.trans[k], int(self.clip_index[k]), start, self.window, rev)
        if self.joint_offset_std > 0:
            item["rot6d"] = offset_body_joints(item["rot6d"], rng, self.joint_offset_std)
        return item


def offset_body_joints(rot6d: torch.Tensor, rng: np.random.Generator, std: float) -> torch.Tensor:
    """(T, 144) windows with each body joint (1 … 23) turned by one random rotation ``Δ``.

    ``R_t' = Δ · R_t``; the 6D columns are rotated as vectors, so no re-orthogonalisation is
    needed. ``Δ = exp(ω)`` with ``ω ~ N(0, std² I₃)`` (radians), one per joint for all frames.
    """
    delta = Rotation.from_rotvec(rng.normal(0.0, std, (NUM_JOINTS - 1, 3))).as_matrix()
    cols = rot6d.reshape(rot6d.shape[0], NUM_JOINTS, 2, 3).to(torch.float64)
    body = torch.einsum("jab,tjcb->tjca", torch.from_numpy(delta), cols[:, 1:])
    out = torch.cat([cols[:, :1], body], dim=1)
    return out.reshape(rot6d.shape).to(rot6d.dtype)


class ValidationWindows(Dataset):
    """Every whole window ``[k·W, (k+1)·W)`` of every clip, in clip order: deterministic.

    With ``cover_tail=True`` a clip whose length is not a multiple of W gets one more window
    aligned to its end (overlapping the previous one), so every frame is covered. Clips shorter
    than W are reported in the log and have no window.
    """

    def __init__(self, clips: Sequence[MotionClip], window: int = 90, cover_tail: bool = False):
        counts = whole_windows(clips, window)
        self.window = window
        self.rot6d = [clip_to_rot6d(c) for c in clips]
        self.trans = [c.trans for c in clips]
        self.index: list[tuple[int, int]] = []
        for i, (clip, n) in enumerate(zip(clips, counts, strict=True)):
            self.index += [(i, k * window) for k in range(n)]
            if cover_tail and n and clip.num_frames % window:
                self.index.append((i, clip.num_frames - window))
        short = [c.name for c, n in zip(clips, counts, strict=True) if n == 0]
        uncovered = 0 if cover_tail else int(sum(c.num_frames % window for c in clips))
        if short or uncovered:
            log.info(
                "Validation windows: %d clips shorter than %d frames (%s), %d tail frames "
                "not covered",
                len(short),
                window,
                short[:10],
                uncovered,
            )
        if not self.index:
            raise ValueError(f"clips: none of the {len(clips)} clips has {window} frames")

    def __len__(self) -> int:
        return len(self.index)

    def __getitem__(self, index: int) -> dict:
        clip, start = self.index[index]
        return _item(self.rot6d[clip], self.trans[clip], clip, start, self.window, False)
