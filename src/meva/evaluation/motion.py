"""Within-window motion: how much of the ground truth's motion inside each window a prediction
reproduces (the video-model counterpart of the VAE evaluation's ``motion_error``).

Conventions: joints (T, J, 3) in metres; values in mm. A sequence's **segments** are the output
frames of each window of its :class:`~meva.evaluation.windows.WindowPlan` (a piece's frames,
clipped to the sequence): for ``none`` and ``cut`` they partition the sequence, one segment per
window, exactly the frames that window's own code decoded; for ``blend`` each window's segment is
its whole span, so overlap frames count in both windows.

Per segment, on its frames that the valid mask keeps (a segment with fewer than two is skipped),
both sides are pelvis-aligned and taken about their own time mean over those frames:

- ``motion_error``: mean over frames and joints of ‖(p_t − p̄) − (g_t − ḡ)‖;
- ``gt_motion``: mean over frames and joints of ‖g_t − ḡ‖, the ground truth's own motion.

Both are aggregated frame-weighted over all segments of all sequences. A prediction held
constant inside every segment scores ``motion_error`` = ``gt_motion`` exactly (it reproduces
none of the motion); a perfect one scores 0. ``reproduced`` = 1 − motion_error / gt_motion is
the share of the motion reproduced.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch

from meva.evaluation.metrics import ArrayLike, align_by_pelvis
from meva.evaluation.windows import WindowPlan

__all__ = ["MotionTally", "plan_segments", "reproduced_share"]

_MIN_FRAMES = 2  # a single frame has no motion about its own mean


def _numpy(x: ArrayLike) -> np.ndarray:
    """A float64 numpy copy of joints given as numpy or torch."""
    if isinstance(x, torch.Tensor):
        x = x.detach().cpu().numpy()
    return np.asarray(x, dtype=np.float64)


def plan_segments(plan: WindowPlan) -> list[tuple[int, int]]:
    """Output-frame spans [start, stop) of every piece of ``plan``, clipped to its N frames
    (padding frames of a sequence shorter than W are not frames of it)."""
    spans = []
    for piece in plan.pieces:
        offset = plan.starts[piece.window]
        start = offset + piece.local_start
        stop = min(offset + piece.local_stop, plan.num_frames)
        if stop > start:
            spans.append((start, stop))
    return spans


def reproduced_share(motion_error: float, gt_motion: float) -> float:
    """1 − motion_error / gt_motion (NaN when the ground truth does not move)."""
    return float(1.0 - motion_error / gt_motion) if gt_motion > 0 else float("nan")


@dataclass
class MotionTally:
    """Frame-weighted sums of the within-window motion over segments (module docstring)."""

    error_sum: float = 0.0  # Σ over kept frames of the per-frame motion error, mm
    gt_sum: float = 0.0  # Σ over kept frames of the ground truth's per-frame motion, mm
    frames: int = 0
    segments: int = 0

    def add(
        self,
        pred: ArrayLike,
        gt: ArrayLike,
        segments: list[tuple[int, int]],
        valid: ArrayLike | None = None,
        pelvis: str | int = "hips_midpoint",
    ) -> None:
        """Add one sequence: ``pred`` and ``gt`` (T, J, 3) metres, its ``segments`` (from
        :func:`plan_segments`), ``valid`` (T,) bool (None: every frame)."""
        p, g = _numpy(pred), _numpy(gt)
        if p.ndim != 3 or p.shape != g.shape:
            raise ValueError(f"pred {p.shape} and gt {g.shape} must have the same shape (T, J, 3)")
        keep = np.ones(len(g), dtype=bool) if valid is None else np.asarray(valid, dtype=bool)
        if keep.shape != (len(g),):
            raise ValueError(f"valid: expected ({len(g)},), got {keep.shape}")
        for start, stop in segments:
            if not 0 <= start < stop <= len(g):
                raise ValueError(f"segment [{start}, {stop}) is outside the {len(g)} frames")
            rows = np.flatnonzero(keep[start:stop]) + start
            if rows.size < _MIN_FRAMES:
                continue
            # Only kept frames are aligned: excluded ones may hold anything, NaN included.
            ps, gs = align_by_pelvis(p[rows], pelvis), align_by_pelvis(g[rows], pelvis)
            dp, dg = ps - ps.mean(axis=0), gs - gs.mean(axis=0)
            self.error_sum += float(np.linalg.norm(dp - dg, axis=-1).mean(axis=1).sum()) * 1000.0
            self.gt_sum += float(np.linalg.norm(dg, axis=-1).mean(axis=1).sum()) * 1000.0
            self.frames += int(rows.size)
            self.segments += 1

    @property
    def motion_error(self) -> float:
        """Frame-weighted mean motion error, mm (NaN before any segment)."""
        return self.error_sum / self.frames if self.frames else float("nan")

    @property
    def gt_motion(self) -> float:
        """Frame-weighted mean ground-truth motion, mm (NaN before any segment)."""
        return self.gt_sum / self.frames if self.frames else float("nan")
