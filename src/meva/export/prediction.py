"""The per-person prediction file (``<name>.npz``), VIBE's output pickle, and the cameras in them.

Cameras (MEVA_REFERENCE §3.8): the network regresses ``pred_cam = (s, tx, ty)`` for the square
crop ``bbox = (cx, cy, b, b)`` (pixels): a body-frame point X lands at crop-normalised
``s·(X + t)``, i.e. at pixel ``c + s·(X + t)·b/2``. In the full image of size ``(W, H)``,
normalised so that [−1, 1] spans each side, the same point is ``sx·(X + tx')`` with

- ``orig_cam = (sx, sy, tx', ty')`` (VIBE's layout): ``sx = s·b/W``, ``sy = s·b/H``,
  ``tx' = tx + 2·(cx − W/2)/(s·b)``, ``ty' = ty + 2·(cy − H/2)/(s·b)`` (derived from the two
  mappings above);
- ``transl`` (T, 3) metres: the body's translation in a pinhole camera of focal length ``f``
  pixels, principal point at the image centre, that projects the body like the weak-perspective
  camera: ``tz = 2·f/(s·b)``, ``tx = tx + 2·(cx − W/2)/(s·b)``, ``ty = ty + 2·(cy − H/2)/(s·b)``;
  without boxes or image size, the crop camera itself (f = 5000 px on a 224 crop,
  :func:`meva.models.projection.camera_translation`). The depth is only as good as the assumed
  ``f`` (default: the image diagonal); x and y follow the person across the image.

The camera frame is OpenCV's (+X right, +Y down, +Z forward); ``pose``'s root is the body's
orientation in it. Joints are in metres in the body's frame (no translation; add ``transl``
for the camera frame).
"""

from __future__ import annotations

import pickle
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
import torch

from meva.models.projection import camera_translation
from meva.store import atomic_write

__all__ = [
    "NPZ_KEYS",
    "camera_frame_translation",
    "orig_camera",
    "vibe_output",
    "write_npz",
    "write_vibe_pickle",
]

NPZ_KEYS: tuple[str, ...] = (
    "pose",
    "betas",
    "joints3d",
    "joints3d_common14",
    "pred_cam",
    "orig_cam",
    "transl",
    "bboxes",
    "keypoints",
    "filled",
    "frame_ids",
    "fps",
    "model_key",
    "model",
)


def _side_and_offsets(
    cam: np.ndarray, bboxes: np.ndarray, image_size: tuple[int, int]
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    w, h = float(image_size[0]), float(image_size[1])
    side = np.maximum(bboxes[:, 2], bboxes[:, 3])
    sb = cam[:, 0] * side
    dx = 2.0 * (bboxes[:, 0] - w / 2.0) / sb
    dy = 2.0 * (bboxes[:, 1] - h / 2.0) / sb
    return sb, dx, dy


def orig_camera(
    pred_cam: np.ndarray, bboxes: np.ndarray | None, image_size: tuple[int, int] | None
) -> np.ndarray:
    """Crop cameras (T, 3) → VIBE's full-image cameras (T, 4) ``(sx, sy, tx, ty)``; NaN where
    the boxes or the image size are unknown."""
    if bboxes is None or image_size is None:
        return np.full((len(pred_cam), 4), np.nan, dtype=np.float32)
    sb, dx, dy = _side_and_offsets(pred_cam, bboxes, image_size)
    out = np.stack(
        [sb / image_size[0], sb / image_size[1], pred_cam[:, 1] + dx, pred_cam[:, 2] + dy], axis=1
    )
    return out.astype(np.float32)


def camera_frame_translation(
    pred_cam: np.ndarray,
    bboxes: np.ndarray | None,
    image_size: tuple[int, int] | None,
    focal_px: float | None = None,
) -> np.ndarray:
    """The body's translation (T, 3) metres in the image's pinhole camera (see the module
    docstring); ``focal_px`` None = the image diagonal."""
    if bboxes is None or image_size is None:
        return camera_translation(torch.from_numpy(pred_cam.astype(np.float32))).numpy()
    f = float(np.hypot(*image_size)) if focal_px is None else float(focal_px)
    sb, dx, dy = _side_and_offsets(pred_cam, bboxes, image_size)
    out = np.stack([pred_cam[:, 1] + dx, pred_cam[:, 2] + dy, 2.0 * f / sb], axis=1)
    return out.astype(np.float32)


def write_npz(path: Path, arrays: Mapping[str, Any]) -> None:
    """The per-person prediction file, compressed, atomically; ``arrays`` holds :data:`NPZ_KEYS`
    (None values are stored as empty float arrays)."""
    missing = [k for k in NPZ_KEYS if k not in arrays]
    if missing:
        raise ValueError(f"write_npz({path}): missing keys {missing}")
    stored = {
        k: np.zeros(0, np.float32) if arrays[k] is None else np.asarray(arrays[k]) for k in NPZ_KEYS
    }
    with atomic_write(path) as stream:
        np.savez_compressed(stream, **stored)


def vibe_output(arrays: Mapping[str, Any], vertices: np.ndarray) -> dict[str, Any]:
    """One person's entry of VIBE's output pickle: ``pred_cam`` (T, 3), ``orig_cam`` (T, 4),
    ``verts`` (T, V, 3), ``pose`` (T, 72), ``betas`` (T, 10), ``joints3d`` (T, 24, 3) (VIBE
    stores its 49 SPIN joints here; these are SMPL-24), ``joints2d`` (T, 14, 3) input keypoints
    in pixels or None, ``bboxes`` (T, 4), ``frame_ids`` (T,)."""
    return {
        "pred_cam": arrays["pred_cam"],
        "orig_cam": arrays["orig_cam"],
        "verts": vertices,
        "pose": arrays["pose"],
        "betas": arrays["betas"],
        "joints3d": arrays["joints3d"],
        "joints2d": arrays["keypoints"],
        "bboxes": arrays["bboxes"],
        "frame_ids": arrays["frame_ids"],
    }


def write_vibe_pickle(path: Path, people: Mapping[int, Mapping[str, Any]]) -> None:
    """VIBE's output file: a pickle of ``{person id: vibe_output(...)}`` holding only numpy
    arrays, ints and None (``meva.safe_pickle`` reads it back)."""
    with atomic_write(path) as stream:
        pickle.dump({int(k): dict(v) for k, v in people.items()}, stream, protocol=4)
