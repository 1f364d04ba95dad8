"""The iterative residual regressor of SPIN/VIBE, used as MEVA's MRR (MEVA_REFERENCE §3.6).

Per frame, ``n_iter`` times (iterative error feedback): concatenate [feature, pose, shape,
camera], run fc1 → dropout → fc2 → dropout, and add the three heads' outputs to the current pose
(144 = 24 joints × 6D, column layout), shape (10 betas) and camera (s, tx, ty). The original has
**no activation** between fc1 and fc2 (``activation="none"``, the faithful default); ``relu`` or
``tanh`` are switches. The heads are initialised with ``xavier_uniform`` at gain 0.01, so the
first updates are small and the regressor starts near its initial values.

``refine_pose=False`` builds no pose head: the pose passes through unchanged while shape and
camera are still regressed from [feature, pose, shape, camera] — MEVA without MRR
(``+ablation=vme_only``), whose 2D loss still needs a shape and a camera.

The feature's share of fc1 is the same at every iteration, so it is computed once per frame; only
the (pose, shape, camera) share is recomputed per iteration. This equals the concatenated fc1.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
from torch import nn
from torch.nn import functional

from meva.models.temporal import Activation, make_activation

__all__ = ["IterativeRegressor", "RegressorOutput"]


@dataclass(frozen=True)
class RegressorOutput:
    """Regressed parameters per row: ``pose`` (M, pose_dim) 6D, ``shape`` (M, shape_dim),
    ``cam`` (M, 3) weak-perspective (s, tx, ty)."""

    pose: torch.Tensor
    shape: torch.Tensor
    cam: torch.Tensor


def _check_rows(x: torch.Tensor, name: str, rows: int, size: int) -> torch.Tensor:
    """``x`` (rows, size), or (size,) broadcast to all rows."""
    if not isinstance(x, torch.Tensor):
        raise TypeError(f"{name}: expected a torch.Tensor, got {type(x).__name__}")
    if x.shape == (size,):
        return x.expand(rows, size)
    if x.shape != (rows, size):
        raise ValueError(
            f"{name}: expected shape ({rows}, {size}) or ({size},), got {tuple(x.shape)}"
        )
    return x


class IterativeRegressor(nn.Module):
    """SPIN/VIBE/MEVA's regressor with switches; see the module docstring.

    Args:
        feature_dim: F, the per-frame feature size read at every iteration.
        pose_dim: 144 (24 joints × 6D); shape_dim: 10; cam_dim: 3.
        hidden_dim: width of fc1 and fc2 (1024).
        n_iter: refinement iterations (3; 0 returns the initial values).
        dropout: dropout after fc1 and after fc2 (0.5).
        activation: ``none`` (the original), ``relu`` or ``tanh`` after fc1 and fc2.
        head_gain: xavier-uniform gain of the three heads' weights (0.01).
        refine_pose: False keeps the pose at its initial value (no pose head).
    """

    def __init__(
        self,
        feature_dim: int,
        pose_dim: int = 144,
        shape_dim: int = 10,
        cam_dim: int = 3,
        hidden_dim: int = 1024,
        n_iter: int = 3,
        dropout: float = 0.5,
        activation: Activation = "none",
        head_gain: float = 0.01,
        refine_pose: bool = True,
    ) -> None:
        super().__init__()
        for name, value in (("feature_dim", feature_dim), ("pose_dim", pose_dim),
                            ("shape_dim", shape_dim), ("cam_dim", cam_dim),
                            ("hidden_dim", hidden_dim)):  # fmt: skip
            if not isinstance(value, int) or isinstance(value, bool) or value < 1:
                raise ValueError(f"{name}: expected a positive integer, got {value!r}")
        if not isinstance(n_iter, int) or isinstance(n_iter, bool) or n_iter < 0:
            raise ValueError(f"n_iter: expected a non-negative integer, got {n_iter!r}")
        if not 0.0 <= float(dropout) < 1.0:
            raise ValueError(f"dropout: expected a probability in [0, 1), got {dropout!r}")
        self.feature_dim, self.pose_dim = feature_dim, pose_dim
        self.shape_dim, self.cam_dim = shape_dim, cam_dim
        self.n_iter = n_iter
        self.refine_pose = bool(refine_pose)
        self.fc1 = nn.Linear(feature_dim + pose_dim + shape_dim + cam_dim, hidden_dim)
        self.fc2 = nn.Linear(hidden_dim, hidden_dim)
        self.act1 = make_activation(activation, "activation")
        self.act2 = make_activation(activation, "activation")
        self.drop1 = nn.Dropout(dropout)
        self.drop2 = nn.Dropout(dropout)
        self.decpose = nn.Linear(hidden_dim, pose_dim) if self.refine_pose else None
        self.decshape = nn.Linear(hidden_dim, shape_dim)
        self.deccam = nn.Linear(hidden_dim, cam_dim)
        for head in (self.decpose, self.decshape, self.deccam):
            if head is not None:
                nn.init.xavier_uniform_(head.weight, gain=head_gain)

    def forward(
        self,
        features: torch.Tensor,
        init_pose: torch.Tensor,
        init_shape: torch.Tensor,
        init_cam: torch.Tensor,
    ) -> RegressorOutput:
        """Features (M, F), initial parameters (M, ·) or (·,) → refined :class:`RegressorOutput`."""
        if not isinstance(features, torch.Tensor) or features.dim() != 2:
            got = tuple(features.shape) if isinstance(features, torch.Tensor) else type(features)
            raise ValueError(f"features: expected a (M, {self.feature_dim}) tensor, got {got}")
        if features.shape[1] != self.feature_dim:
            raise ValueError(
                f"features: the regressor reads {self.feature_dim}-d features, got "
                f"{features.shape[1]}-d"
            )
        M = features.shape[0]
        pose = _check_rows(init_pose, "init_pose", M, self.pose_dim)
        shape = _check_rows(init_shape, "init_shape", M, self.shape_dim)
        cam = _check_rows(init_cam, "init_cam", M, self.cam_dim)
        d = self.feature_dim
        w_feature, w_state = self.fc1.weight[:, :d], self.fc1.weight[:, d:]
        feature_part = (
            functional.linear(features, w_feature, self.fc1.bias) if self.n_iter else None
        )
        for _ in range(self.n_iter):
            state = torch.cat([pose, shape, cam], dim=1)
            h = self.drop1(self.act1(feature_part + functional.linear(state, w_state)))
            h = self.drop2(self.act2(self.fc2(h)))
            if self.decpose is not None:
                pose = pose + self.decpose(h)
            shape = shape + self.decshape(h)
            cam = cam + self.deccam(h)
        return RegressorOutput(pose=pose, shape=shape, cam=cam)
