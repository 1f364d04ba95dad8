"""Rotation conversions, batched over any leading shape and differentiable.

Conventions (the same everywhere in meva):

- Column vectors: a rotation acts as ``R @ x``.
- Angles in radians. Axis-angle ``aa`` is (..., 3): unit axis times angle.
- Quaternions ``quat`` are (..., 4) with the real part **first**: (w, x, y, z). (roma and
  scipy default to x-y-z-w; the conversion happens only inside this module.)
- Rotation matrices ``rotmat`` are (..., 3, 3).
- 6D ``rot6d`` is (..., 6): the first two **columns** of R, stored
  ``[R00, R10, R20, R01, R11, R21]`` (MEVA's layout), decoded by Gram–Schmidt.
  SPIN/VIBE's layout reads the same two columns row by row, ``[R00, R01, R10, R11, R20, R21]``;
  convert it at the I/O boundary with :func:`rot6d_spin_to_canonical`.

Function names follow ``<from>_to_<to>`` over the tokens ``aa``, ``quat``, ``rotmat``, ``rot6d``.
The numerics (Rodrigues with a Taylor branch near 0, Markley's matrix-to-quaternion, stable
quaternion-to-axis-angle near π) come from :mod:`roma`; this module fixes the conventions.
"""

from __future__ import annotations

import roma
import torch

__all__ = [
    "aa_to_quat",
    "aa_to_rot6d",
    "aa_to_rotmat",
    "quat_canonical",
    "quat_fix_continuity",
    "quat_slerp",
    "quat_to_aa",
    "quat_to_rotmat",
    "rot6d_canonical_to_spin",
    "rot6d_spin_to_canonical",
    "rot6d_to_aa",
    "rot6d_to_rotmat",
    "rotmat_to_aa",
    "rotmat_to_quat",
    "rotmat_to_rot6d",
]

# Index maps between the two 6D layouts: canonical[i] = spin[_SPIN_TO_CANONICAL[i]].
# canonical = [R00, R10, R20, R01, R11, R21]; spin = [R00, R01, R10, R11, R20, R21].
_SPIN_TO_CANONICAL = (0, 2, 4, 1, 3, 5)
_CANONICAL_TO_SPIN = (0, 3, 1, 4, 2, 5)


def _check_last(x: torch.Tensor, size: tuple[int, ...], name: str) -> None:
    """Raise an error naming ``name`` unless ``x`` is a float tensor ending in ``size``."""
    if not isinstance(x, torch.Tensor):
        raise TypeError(f"{name}: expected a torch.Tensor, got {type(x).__name__}")
    if tuple(x.shape[x.dim() - len(size) :]) != size or x.dim() < len(size):
        want = "(..., " + ", ".join(map(str, size)) + ")"
        raise ValueError(f"{name}: expected shape {want}, got {tuple(x.shape)}")
    if not x.is_floating_point():
        raise TypeError(f"{name}: expected a floating-point tensor, got {x.dtype}")


def _wxyz_to_xyzw(q: torch.Tensor) -> torch.Tensor:
    return torch.cat([q[..., 1:], q[..., :1]], dim=-1)


def _xyzw_to_wxyz(q: torch.Tensor) -> torch.Tensor:
    return torch.cat([q[..., 3:], q[..., :3]], dim=-1)


def aa_to_rotmat(aa: torch.Tensor) -> torch.Tensor:
    """Axis-angle (..., 3) → rotation matrix (..., 3, 3).

    Rodrigues, R = I + a·K + b·K² with K = [aa]×, a = sin θ/θ, b = (1 − cos θ)/θ²;
    both coefficients switch to their Taylor series for θ² < 1e-6 (exact to float64 rounding
    there, and with finite gradients at θ = 0). Written out rather than via roma because the
    body model's forward kinematics spends most of its time here.
    """
    _check_last(aa, (3,), "aa")
    theta2 = (aa * aa).sum(dim=-1, keepdim=True)
    small = theta2 < 1e-6
    safe2 = torch.where(small, torch.ones_like(theta2), theta2)
    theta = safe2.sqrt()
    a = torch.where(small, 1.0 - theta2 / 6.0, torch.sin(theta) / theta)
    b = torch.where(small, 0.5 - theta2 / 24.0, (1.0 - torch.cos(theta)) / safe2)
    # K² = aa·aaᵀ − θ²·I, so R = (1 − b·θ²)·I + a·K + b·aa·aaᵀ, written entry by entry.
    ax, ay, az = (a * aa).unbind(dim=-1)
    bx, by, bz = (b * aa).unbind(dim=-1)
    x, y, z = aa.unbind(dim=-1)
    c = (1.0 - b * theta2)[..., 0]
    entries = [
        c + bx * x, bx * y - az, bx * z + ay,
        by * x + az, c + by * y, by * z - ax,
        bz * x - ay, bz * y + ax, c + bz * z,
    ]  # fmt: skip
    return torch.stack(entries, dim=-1).unflatten(-1, (3, 3))


def rotmat_to_quat(rotmat: torch.Tensor) -> torch.Tensor:
    """Rotation matrix (..., 3, 3) → unit quaternion (..., 4), (w, x, y, z), with w ≥ 0."""
    _check_last(rotmat, (3, 3), "rotmat")
    return quat_canonical(_xyzw_to_wxyz(roma.rotmat_to_unitquat(rotmat)))


def quat_to_rotmat(quat: torch.Tensor) -> torch.Tensor:
    """Quaternion (..., 4), (w, x, y, z), normalised first → rotation matrix (..., 3, 3)."""
    _check_last(quat, (4,), "quat")
    q = quat / quat.norm(dim=-1, keepdim=True).clamp_min(torch.finfo(quat.dtype).tiny)
    return roma.unitquat_to_rotmat(_wxyz_to_xyzw(q))


def quat_to_aa(quat: torch.Tensor) -> torch.Tensor:
    """Unit quaternion (..., 4), (w, x, y, z) → axis-angle (..., 3) with angle in [0, π]."""
    _check_last(quat, (4,), "quat")
    return roma.unitquat_to_rotvec(_wxyz_to_xyzw(quat_canonical(quat)))


def aa_to_quat(aa: torch.Tensor) -> torch.Tensor:
    """Axis-angle (..., 3) → unit quaternion (..., 4), (w, x, y, z), with w ≥ 0."""
    _check_last(aa, (3,), "aa")
    return quat_canonical(_xyzw_to_wxyz(roma.rotvec_to_unitquat(aa)))


def rotmat_to_aa(rotmat: torch.Tensor) -> torch.Tensor:
    """Rotation matrix (..., 3, 3) → axis-angle (..., 3), angle in [0, π] (via the quaternion)."""
    _check_last(rotmat, (3, 3), "rotmat")
    return roma.unitquat_to_rotvec(roma.rotmat_to_unitquat(rotmat))


def rotmat_to_rot6d(rotmat: torch.Tensor) -> torch.Tensor:
    """Rotation matrix (..., 3, 3) → 6D (..., 6): the first two columns, column layout."""
    _check_last(rotmat, (3, 3), "rotmat")
    return torch.cat([rotmat[..., :, 0], rotmat[..., :, 1]], dim=-1)


def rot6d_to_rotmat(rot6d: torch.Tensor) -> torch.Tensor:
    """6D (..., 6) in the column layout → rotation matrix (..., 3, 3) by Gram–Schmidt.

    Column 0 is a/‖a‖, column 1 is b minus its projection on column 0, normalised, and column 2
    is their cross product, so any 6-vector with independent halves maps to a rotation.
    """
    _check_last(rot6d, (6,), "rot6d")
    two_columns = torch.stack([rot6d[..., 0:3], rot6d[..., 3:6]], dim=-1)  # (..., 3, 2)
    return roma.special_gramschmidt(two_columns)


def aa_to_rot6d(aa: torch.Tensor) -> torch.Tensor:
    """Axis-angle (..., 3) → 6D (..., 6), column layout."""
    return rotmat_to_rot6d(aa_to_rotmat(aa))


def rot6d_to_aa(rot6d: torch.Tensor) -> torch.Tensor:
    """6D (..., 6), column layout → axis-angle (..., 3)."""
    return rotmat_to_aa(rot6d_to_rotmat(rot6d))


def rot6d_spin_to_canonical(rot6d_spin: torch.Tensor) -> torch.Tensor:
    """SPIN/VIBE 6D ``[R00,R01,R10,R11,R20,R21]`` → meva's ``[R00,R10,R20,R01,R11,R21]``."""
    _check_last(rot6d_spin, (6,), "rot6d_spin")
    return rot6d_spin[..., list(_SPIN_TO_CANONICAL)]


def rot6d_canonical_to_spin(rot6d: torch.Tensor) -> torch.Tensor:
    """meva's 6D ``[R00,R10,R20,R01,R11,R21]`` → SPIN/VIBE's ``[R00,R01,R10,R11,R20,R21]``."""
    _check_last(rot6d, (6,), "rot6d")
    return rot6d[..., list(_CANONICAL_TO_SPIN)]


def quat_canonical(quat: torch.Tensor) -> torch.Tensor:
    """Flip each quaternion (w, x, y, z) to the hemisphere w ≥ 0 (q and −q are one rotation)."""
    _check_last(quat, (4,), "quat")
    sign = torch.where(quat[..., :1] < 0, -1.0, 1.0).to(quat.dtype)
    return quat * sign


def quat_fix_continuity(quat: torch.Tensor, dim: int = 0) -> torch.Tensor:
    """Flip signs along ``dim`` (time) so consecutive quaternions have a non-negative dot product.

    Needed before filtering quaternions over time: q and −q are the same rotation, but averaging
    them is not.
    """
    _check_last(quat, (4,), "quat")
    dim = dim % quat.dim()
    if dim == quat.dim() - 1:
        raise ValueError("quat_fix_continuity: dim must be a time axis, not the quaternion axis")
    q = quat.movedim(dim, 0)
    dots = (q[1:] * q[:-1]).sum(dim=-1, keepdim=True)
    flips = torch.cumprod(torch.where(dots < 0, -1.0, 1.0).to(q.dtype), dim=0)
    q = torch.cat([q[:1], q[1:] * flips], dim=0)
    return q.movedim(0, dim)


def quat_slerp(q0: torch.Tensor, q1: torch.Tensor, t: float | torch.Tensor) -> torch.Tensor:
    """Spherical linear interpolation along the shortest arc, (w, x, y, z) quaternions.

    ``q0`` and ``q1`` broadcast against each other; ``t`` is a float or a tensor broadcasting
    against ``q0[..., 0]`` (0 gives q0, 1 gives q1).
    """
    _check_last(q0, (4,), "q0")
    _check_last(q1, (4,), "q1")
    q0, q1 = torch.broadcast_tensors(q0, q1)
    t = torch.as_tensor(t, dtype=q0.dtype, device=q0.device)
    t = t.expand(q0.shape[:-1]).unsqueeze(-1)
    dot = (q0 * q1).sum(dim=-1, keepdim=True)
    q1 = torch.where(dot < 0, -q1, q1)
    dot = dot.abs().clamp(max=1.0)
    theta = torch.acos(dot)
    sin_theta = torch.sin(theta)
    # Near-identical quaternions: fall back to normalised lerp, which is exact to first order.
    close = sin_theta < 1e-6
    safe_sin = torch.where(close, torch.ones_like(sin_theta), sin_theta)
    w0 = torch.where(close, 1.0 - t, torch.sin((1.0 - t) * theta) / safe_sin)
    w1 = torch.where(close, t, torch.sin(t * theta) / safe_sin)
    out = w0 * q0 + w1 * q1
    return out / out.norm(dim=-1, keepdim=True)
