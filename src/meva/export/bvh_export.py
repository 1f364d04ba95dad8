"""A BVH file of the SMPL-24 skeleton: offsets from the body model, root translation from the
camera, one frame per input frame.

Conventions of the file written:

- World: the camera frame turned 180° about its x axis (:data:`CAMERA_TO_BVH`), so +Y is up,
  +X is the image's right and +Z points from the scene towards the camera (the y-up frame
  animation tools expect). Units: centimetres (:data:`BVH_UNITS_PER_METRE`).
- Skeleton: SMPL's 24 joints and tree (:data:`meva.geometry.joints.SMPL24_NAMES` /
  ``SMPL_PARENTS``); each OFFSET is the joint's rest position minus its parent's, from the body
  model shaped with one set of betas (the sequence's mean), so the rest pose is SMPL's T-pose
  facing +Z. End Sites: the head top above the head, half the last bone beyond the feet and
  hands.
- Channels: the root ``Xposition Yposition Zposition Zrotation Xrotation Yrotation``, every other
  joint ``Zrotation Xrotation Yrotation`` — intrinsic Z-X-Y Euler angles in degrees, the
  reading of :mod:`meva.motion.bvh`. A joint's rotation is SMPL's local rotation (BVH and SMPL
  share ``x_parent = R @ x_local + offset``); the root's is ``CAMERA_TO_BVH @ R_root``, its
  position ``CAMERA_TO_BVH @ (J_root + transl)``.
"""

from __future__ import annotations

import io
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

from meva.geometry.joints import SMPL24_NAMES, SMPL_PARENTS
from meva.store import atomic_write

__all__ = ["BVH_UNITS_PER_METRE", "CAMERA_TO_BVH", "smpl_bvh_text", "write_smpl_bvh"]

CAMERA_TO_BVH = np.diag([1.0, -1.0, -1.0])
BVH_UNITS_PER_METRE = 100.0
_LEAVES_END_FRACTION = 0.5
_HEAD = 15


def _children(joint: int) -> list[int]:
    return [j for j, p in enumerate(SMPL_PARENTS) if p == joint]


def _hierarchy(rest: np.ndarray, headtop: np.ndarray | None) -> list[str]:
    scale = BVH_UNITS_PER_METRE
    lines = ["HIERARCHY"]

    def joint(j: int, depth: int) -> None:
        pad = "  " * depth
        offset = np.zeros(3) if j == 0 else (rest[j] - rest[SMPL_PARENTS[j]]) * scale
        lines.append(f"{pad}{'ROOT' if j == 0 else 'JOINT'} {SMPL24_NAMES[j]}")
        lines.append(pad + "{")
        lines.append(f"{pad}  OFFSET {offset[0]:.6f} {offset[1]:.6f} {offset[2]:.6f}")
        if j == 0:
            lines.append(
                f"{pad}  CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation"
            )
        else:
            lines.append(f"{pad}  CHANNELS 3 Zrotation Xrotation Yrotation")
        kids = _children(j)
        for k in kids:
            joint(k, depth + 1)
        if not kids:
            if j == _HEAD and headtop is not None:
                end = (headtop - rest[j]) * scale
            else:
                end = (rest[j] - rest[SMPL_PARENTS[j]]) * scale * _LEAVES_END_FRACTION
            lines.extend(
                [
                    f"{pad}  End Site",
                    pad + "  {",
                    f"{pad}    OFFSET {end[0]:.6f} {end[1]:.6f} {end[2]:.6f}",
                    pad + "  }",
                ]
            )
        lines.append(pad + "}")

    joint(0, 0)
    return lines


def smpl_bvh_text(
    rotmat: np.ndarray,
    rest_joints: np.ndarray,
    transl: np.ndarray,
    fps: float,
    headtop: np.ndarray | None = None,
) -> str:
    """The BVH text of a sequence: ``rotmat`` (T, 24, 3, 3) SMPL local rotations (root in the
    camera frame), ``rest_joints`` (24, 3) metres, ``transl`` (T, 3) metres in the camera frame,
    ``fps`` the frame rate, ``headtop`` (3,) the rest head top (End Site of the head)."""
    rotmat = np.asarray(rotmat, dtype=np.float64)
    if rotmat.ndim != 4 or rotmat.shape[1:] != (24, 3, 3):
        raise ValueError(f"rotmat: expected (T, 24, 3, 3), got {rotmat.shape}")
    num = rotmat.shape[0]
    if np.shape(rest_joints) != (24, 3) or np.shape(transl) != (num, 3):
        raise ValueError(
            f"rest_joints/transl: expected (24, 3) and ({num}, 3), got "
            f"{np.shape(rest_joints)} and {np.shape(transl)}"
        )
    if not fps > 0:
        raise ValueError(f"fps: expected a positive frame rate, got {fps}")
    local = rotmat.copy()
    local[:, 0] = CAMERA_TO_BVH @ local[:, 0]
    root = (np.asarray(transl, np.float64) + rest_joints[0]) @ CAMERA_TO_BVH.T
    euler = Rotation.from_matrix(local.reshape(-1, 3, 3)).as_euler("ZXY", degrees=True)
    order = [j for j in _dfs_order()]
    euler = euler.reshape(num, 24, 3)[:, order]
    values = np.concatenate([root * BVH_UNITS_PER_METRE, euler.reshape(num, -1)], axis=1)
    out = io.StringIO()
    out.write("\n".join(_hierarchy(np.asarray(rest_joints, np.float64), headtop)) + "\n")
    out.write(f"MOTION\nFrames: {num}\nFrame Time: {1.0 / fps:.8f}\n")
    np.savetxt(out, values, fmt="%.6f")
    return out.getvalue()


def _dfs_order() -> list[int]:
    """SMPL joints in the order the hierarchy writes them (depth first, children by index)."""
    order: list[int] = []

    def visit(j: int) -> None:
        order.append(j)
        for k in _children(j):
            visit(k)

    visit(0)
    return order


def write_smpl_bvh(
    path: Path,
    rotmat: np.ndarray,
    rest_joints: np.ndarray,
    transl: np.ndarray,
    fps: float,
    headtop: np.ndarray | None = None,
) -> None:
    """:func:`smpl_bvh_text` written to ``path`` atomically."""
    text = smpl_bvh_text(rotmat, rest_joints, transl, fps, headtop)
    with atomic_write(path, "w") as stream:
        stream.write(text)
