"""From regressed SMPL parameters to a video model's outputs: body joints and the §3.8 camera.

The camera (MEVA_REFERENCE §3.8, identical in SPIN/VIBE/MEVA): the network regresses
``cam = (s, tx, ty)`` per frame; it stands for the translation ``(tx, ty, 2·f/(C·s + ε))`` of the
body, a perspective camera of focal length ``f`` = :data:`FOCAL_LENGTH` pixels with principal
point 0 and identity rotation, on a crop of :data:`CROP_SIZE` pixels; dividing by ``C/2`` gives
crop-normalised coordinates in [−1, 1] — the convention of the datasets' ``kp2d``
(:func:`meva.video.camera.normalize_to_crop`). With f = 5000 the camera is effectively weak
perspective: ``x ≈ s·(X + tx)``. The formulas live in :mod:`meva.video.camera` (the data layer
that also fits ground-truth cameras); this module names them for the models.

:func:`parameter_outputs` turns the regressed 6D pose, shape and camera into everything a model
returns per frame: rotation matrices, axis-angle, common-14 and SMPL-24 joints through the body
model (no translation: the body's own frame, the root rotation in the camera frame) and the
projected 2D keypoints.
"""

from __future__ import annotations

import torch

from meva.geometry.body import BodyModel
from meva.geometry.rotations import rot6d_to_rotmat, rotmat_to_aa
from meva.precision import full_precision
from meva.video.camera import CROP_SIZE as _CROP_SIZE
from meva.video.camera import WEAK_FOCAL_LENGTH, weak_perspective_project

__all__ = [
    "CAMERA_PARAMS",
    "CROP_SIZE",
    "FOCAL_LENGTH",
    "NUM_POSE_JOINTS",
    "SCALE_EPS",
    "camera_translation",
    "parameter_outputs",
    "project_to_crop",
]

FOCAL_LENGTH: float = WEAK_FOCAL_LENGTH
CROP_SIZE: float = _CROP_SIZE
# Guards 1/s in the depth when the regressed scale reaches 0 (the original's 1e-9).
SCALE_EPS: float = 1e-9
CAMERA_PARAMS: tuple[str, str, str] = ("s", "tx", "ty")
NUM_POSE_JOINTS = 24
_ROT6D = 6


def camera_translation(cam: torch.Tensor) -> torch.Tensor:
    """Weak-perspective cameras (..., 3) ``(s, tx, ty)`` → body translations (..., 3), metres,
    ``(tx, ty, 2·f/(C·s + ε))`` in the crop camera of focal length f and crop size C."""
    if cam.shape[-1] != 3:
        raise ValueError(f"cam: expected (..., 3) = (s, tx, ty), got {tuple(cam.shape)}")
    depth = 2.0 * FOCAL_LENGTH / (CROP_SIZE * cam[..., 0] + SCALE_EPS)
    return torch.stack([cam[..., 1], cam[..., 2], depth], dim=-1)


def project_to_crop(points: torch.Tensor, cam: torch.Tensor) -> torch.Tensor:
    """3D points (..., J, 3) in the body frame, cameras (..., 3) → crop-normalised (..., J, 2)."""
    return weak_perspective_project(points, cam)


def parameter_outputs(
    body: BodyModel,
    pose_6d: torch.Tensor,
    shape: torch.Tensor,
    cam: torch.Tensor,
    with_smpl24: bool = True,
    with_vertices: bool = False,
    with_pose_aa: bool = True,
) -> dict[str, torch.Tensor]:
    """Per-frame outputs of regressed parameters, all with leading shape (N, T).

    Inputs: ``pose_6d`` (N, T, 144) (24 joints × 6D, column layout), ``shape`` (N, T, 10),
    ``cam`` (N, T, 3). Returns ``cam``, ``pose_6d``, ``rotmat`` (N, T, 24, 3, 3), ``pose_aa``
    (N, T, 24, 3) (with ``with_pose_aa``), ``shape``, ``joints3d`` (N, T, 14, 3) common-14 and
    ``kp2d`` (N, T, 14, 2) crop-normalised; ``joints3d_smpl24`` (N, T, 24, 3) with
    ``with_smpl24`` and ``vertices`` (N, T, V, 3) with ``with_vertices``. The axis-angle pose
    costs a rotation-matrix-to-quaternion conversion per joint and frame; callers that read only
    the losses' outputs (training without a motion discriminator, windowed inference that
    stitches the 6D poses) skip it with ``with_pose_aa=False``. Joints are in metres in the
    body's frame (no translation).
    """
    if pose_6d.dim() != 3 or pose_6d.shape[-1] != NUM_POSE_JOINTS * _ROT6D:
        raise ValueError(f"pose_6d: expected (N, T, 144), got {tuple(pose_6d.shape)}")
    lead = pose_6d.shape[:2]
    if shape.shape != (*lead, body.num_betas) or cam.shape != (*lead, 3):
        raise ValueError(
            f"shape/cam: expected {(*lead, body.num_betas)} and {(*lead, 3)}, got "
            f"{tuple(shape.shape)} and {tuple(cam.shape)}"
        )
    # fp32 under mixed precision too: Gram-Schmidt and the kinematic chain lose millimetres to
    # bf16 rounding (the parameters come out of bf16 products; see meva.precision).
    pose_6d, shape, cam = pose_6d.float(), shape.float(), cam.float()
    with full_precision(pose_6d.device.type):
        rotmat = rot6d_to_rotmat(pose_6d.reshape(*lead, NUM_POSE_JOINTS, _ROT6D))
        joints14 = body.common14(rotmat, shape)
        out = {
            "cam": cam,
            "pose_6d": pose_6d,
            "rotmat": rotmat,
            "shape": shape,
            "joints3d": joints14,
            "kp2d": project_to_crop(joints14, cam),
        }
        if with_pose_aa:
            out["pose_aa"] = rotmat_to_aa(rotmat)
        if with_smpl24:
            out["joints3d_smpl24"] = body.joints(rotmat, shape)
        if with_vertices:
            out["vertices"] = body(rotmat, shape).vertices
    return out
