"""Left/right mirroring of SMPL poses and of point sets, through the x = 0 plane.

The body's +X points to its left, so mirroring is x → −x. For axis-angle joint rotations the
mirror M R M (M = diag(−1, 1, 1)) is the axis-angle (x, y, z) → (x, −y, −z), applied to every
joint including the root, with the left and right joints swapped by
:data:`~meva.geometry.joints.SMPL24_MIRROR` (MEVA's LR augmentation; its Euler-angle recipe is
this exact map). For a left/right symmetric body,
``joints(mirror_aa(p), betas, mirror_translation(t)) == mirror_points(joints(p, betas, t),
SMPL24_MIRROR)``.

Every function takes numpy arrays or torch tensors and returns the same type, without modifying
its input.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TypeVar

import numpy as np
import torch

from meva.geometry.joints import SMPL24_MIRROR

ArrayT = TypeVar("ArrayT", np.ndarray, torch.Tensor)

__all__ = ["mirror_aa", "mirror_points", "mirror_translation"]


def _check(x: object, name: str, trailing: tuple[int | None, ...]) -> None:
    if not isinstance(x, np.ndarray | torch.Tensor):
        raise TypeError(f"{name}: expected a numpy array or torch tensor, got {type(x).__name__}")
    shape = tuple(x.shape)
    n = len(trailing)
    ok = len(shape) >= n and all(
        t is None or t == s for t, s in zip(trailing, shape[-n:], strict=True)
    )
    if not ok:
        want = "(..., " + ", ".join("J" if t is None else str(t) for t in trailing) + ")"
        raise ValueError(f"{name}: expected shape {want}, got {shape}")


def _sign(x: ArrayT, signs: tuple[float, float, float]) -> ArrayT:
    if isinstance(x, torch.Tensor):
        return x * torch.tensor(signs, dtype=x.dtype, device=x.device)
    return x * np.asarray(signs, dtype=x.dtype if x.dtype.kind == "f" else np.float64)


def _permute(x: ArrayT, permutation: Sequence[int]) -> ArrayT:
    index = list(permutation)
    return x[..., index, :]


def mirror_aa(poses: ArrayT) -> ArrayT:
    """Mirror SMPL-24 axis-angle poses (..., 24, 3): swap sides, then (x, y, z) → (x, −y, −z).

    Its own inverse: ``mirror_aa(mirror_aa(p)) == p``.
    """
    _check(poses, "poses", (len(SMPL24_MIRROR), 3))
    return _sign(_permute(poses, SMPL24_MIRROR), (1.0, -1.0, -1.0))


def mirror_points(points: ArrayT, permutation: Sequence[int]) -> ArrayT:
    """Mirror points (..., J, 3) through x = 0 and reorder: ``out[..., i] = M · in[..., perm[i]]``.

    ``permutation`` is the joint set's left/right swap, e.g.
    :data:`~meva.geometry.joints.SMPL24_MIRROR` or ``COMMON14_MIRROR``.
    """
    _check(points, "points", (None, 3))
    count = points.shape[-2]
    perm = list(permutation)
    if sorted(perm) != list(range(count)):
        raise ValueError(
            f"permutation: expected a permutation of range({count}) for {count} points, got {perm}"
        )
    return _sign(_permute(points, perm), (-1.0, 1.0, 1.0))


def mirror_translation(transl: ArrayT) -> ArrayT:
    """Mirror root translations (..., 3) through x = 0: (x, y, z) → (−x, y, z)."""
    _check(transl, "transl", (3,))
    return _sign(transl, (-1.0, 1.0, 1.0))
