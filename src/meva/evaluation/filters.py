"""Post-filters on predicted joint rotations, applied at evaluation time before forward kinematics.

Input: joint rotations over time, either axis-angle (T, J, 3) or rotation matrices (T, J, 3, 3),
as a numpy array or a torch tensor; time is axis 0 and is assumed uniformly sampled. Every filter
returns the same form, type, dtype (and device) it was given. Internally the rotations become unit
quaternions (w, x, y, z) in float64 (:mod:`meva.geometry.rotations`); axis-angle comes back with
angles in [0, π] (the same rotation as the input, possibly another axis-angle of it).

Filters (select one by name with :func:`make_filter`):

- ``none``: the identity (returns the input object itself).
- ``average`` (the paper, supp. §3): q_t ← slerp(q_t, q_{t+1}, 0.5) using the unfiltered
  neighbours; the last frame is unchanged. Non-causal by one frame.
- ``causal_slerp`` (the original code's ``quat_smooth``, MEVA_REFERENCE §7.14): quaternion
  signs made continuous over time, then q̃_0 = q_0 and q̃_t = slerp(q̃_{t−1}, q_t, ratio).
  ``ratio`` is the fraction of the way from the previous *filtered* rotation to the current raw
  one: 1 disables the filter, small values smooth more (and lag more). Default 0.3 (the code's
  ``meva_model.py``).
- ``one_euro``: the One-Euro filter (Casiez et al., CHI 2012) on the four quaternion components
  after sign continuity, renormalised on output. Its cutoff adapts per joint to the speed:
  f_c = min_cutoff + beta·‖dq̂/dt‖ (Hz, the norm over the four components), with the derivative
  itself low-passed at ``d_cutoff`` Hz; ``fps`` sets the sampling interval.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from types import MappingProxyType

import numpy as np
import torch

from meva.checks import checked_number
from meva.geometry.rotations import (
    aa_to_quat,
    quat_fix_continuity,
    quat_slerp,
    quat_to_aa,
    quat_to_rotmat,
    rotmat_to_quat,
)

__all__ = [
    "FILTERS",
    "AverageFilter",
    "CausalSlerpFilter",
    "NoFilter",
    "OneEuroFilter",
    "make_filter",
]

Rotations = np.ndarray | torch.Tensor


def _to_quats(rotations: Rotations) -> tuple[torch.Tensor, str]:
    """(T, J, 3) axis-angle or (T, J, 3, 3) matrices → float64 quaternions (T, J, 4), form."""
    if isinstance(rotations, np.ndarray):
        x = torch.from_numpy(np.asarray(rotations, dtype=np.float64))
    elif isinstance(rotations, torch.Tensor):
        x = rotations.detach().to(torch.float64)
    else:
        raise TypeError(
            f"rotations: expected a numpy array or torch tensor, got {type(rotations).__name__}"
        )
    if x.dim() == 3 and x.shape[-1] == 3:
        form = "aa"
    elif x.dim() == 4 and x.shape[-2:] == (3, 3):
        form = "rotmat"
    else:
        raise ValueError(
            "rotations: expected axis-angle (T, J, 3) or rotation matrices (T, J, 3, 3), "
            f"got {tuple(x.shape)}"
        )
    if x.shape[0] == 0:
        raise ValueError("rotations: the sequence has no frames")
    if not torch.isfinite(x).all():
        raise ValueError("rotations: contains NaN or infinite values")
    return (aa_to_quat(x) if form == "aa" else rotmat_to_quat(x)), form


def _from_quats(quats: torch.Tensor, form: str, like: Rotations) -> Rotations:
    out = quat_to_aa(quats) if form == "aa" else quat_to_rotmat(quats)
    if isinstance(like, np.ndarray):
        return out.numpy().astype(like.dtype, copy=False)
    return out.to(dtype=like.dtype, device=like.device)


@dataclass(frozen=True)
class NoFilter:
    """The identity filter: returns its input unchanged (the same object)."""

    def __call__(self, rotations: Rotations) -> Rotations:
        """Return ``rotations`` after checking its shape."""
        _to_quats(rotations)
        return rotations


@dataclass(frozen=True)
class AverageFilter:
    """The paper's average filter: q_t ← slerp(q_t, q_{t+1}, 0.5); the last frame unchanged."""

    def __call__(self, rotations: Rotations) -> Rotations:
        """Filter (T, J, 3) axis-angle or (T, J, 3, 3) matrices; same form and type back."""
        q, form = _to_quats(rotations)
        if q.shape[0] > 1:
            q = torch.cat([quat_slerp(q[:-1], q[1:], 0.5), q[-1:]], dim=0)
        return _from_quats(q, form, rotations)


@dataclass(frozen=True)
class CausalSlerpFilter:
    """The original code's recursive filter q̃_t = slerp(q̃_{t−1}, q_t, ratio), causal.

    ``ratio`` ∈ (0, 1]: the weight of the current raw rotation (1 = no smoothing).
    """

    ratio: float = 0.3

    def __post_init__(self) -> None:
        checked_number(self.ratio, "causal_slerp.ratio", high=1.0)

    def __call__(self, rotations: Rotations) -> Rotations:
        """Filter (T, J, 3) axis-angle or (T, J, 3, 3) matrices; same form and type back."""
        q, form = _to_quats(rotations)
        q = quat_fix_continuity(q, dim=0)
        out = [q[0]]
        for t in range(1, q.shape[0]):
            out.append(quat_slerp(out[-1], q[t], self.ratio))
        return _from_quats(torch.stack(out), form, rotations)


def _smoothing_factor(cutoff_hz: torch.Tensor | float, fps: float) -> torch.Tensor | float:
    """Exponential smoothing factor of a first-order low-pass at ``cutoff_hz``, sampled at fps."""
    tau = 1.0 / (2.0 * math.pi * cutoff_hz)
    return 1.0 / (1.0 + tau * fps)


@dataclass(frozen=True)
class OneEuroFilter:
    """One-Euro filter on quaternion components (sign-continuous), renormalised on output.

    ``min_cutoff`` (Hz): cutoff at rest (lower = smoother); ``beta`` (s): how fast the cutoff rises
    with the speed of the quaternion (higher = less lag); ``d_cutoff`` (Hz): cutoff of the speed
    estimate; ``fps``: sampling rate of the sequence.
    """

    min_cutoff: float = 1.0
    beta: float = 2.0
    d_cutoff: float = 1.0
    fps: float = 30.0

    def __post_init__(self) -> None:
        checked_number(self.min_cutoff, "one_euro.min_cutoff")
        checked_number(self.beta, "one_euro.beta", low_inclusive=True)
        checked_number(self.d_cutoff, "one_euro.d_cutoff")
        checked_number(self.fps, "one_euro.fps")

    def __call__(self, rotations: Rotations) -> Rotations:
        """Filter (T, J, 3) axis-angle or (T, J, 3, 3) matrices; same form and type back."""
        q, form = _to_quats(rotations)
        q = quat_fix_continuity(q, dim=0)
        a_d = _smoothing_factor(self.d_cutoff, self.fps)
        smoothed = [q[0]]
        speed = torch.zeros_like(q[0])
        for t in range(1, q.shape[0]):
            prev = smoothed[-1]
            speed = speed + a_d * ((q[t] - prev) * self.fps - speed)
            cutoff = self.min_cutoff + self.beta * speed.norm(dim=-1, keepdim=True)
            a = _smoothing_factor(cutoff, self.fps)
            smoothed.append(prev + a * (q[t] - prev))
        out = torch.stack(smoothed)
        return _from_quats(out / out.norm(dim=-1, keepdim=True), form, rotations)


RotationFilter = Callable[[Rotations], Rotations]

FILTERS: Mapping[str, type] = MappingProxyType(
    {
        "none": NoFilter,
        "average": AverageFilter,
        "causal_slerp": CausalSlerpFilter,
        "one_euro": OneEuroFilter,
    }
)


def make_filter(name: str, **params: float) -> RotationFilter:
    """Build the filter registered as ``name`` (see :data:`FILTERS`) with its named parameters."""
    if name not in FILTERS:
        raise ValueError(f"post_filter: expected one of {sorted(FILTERS)}, got {name!r}")
    cls = FILTERS[name]
    allowed = sorted(cls.__dataclass_fields__)
    unknown = sorted(set(params) - set(allowed))
    if unknown:
        raise TypeError(
            f"post_filter {name!r}: unknown parameter(s) {unknown}; accepted: {allowed or 'none'}"
        )
    return cls(**params)
