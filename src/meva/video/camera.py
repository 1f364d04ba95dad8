"""The simulated camera: placement, world→camera transforms, projection and crop normalisation.

Frames and units:

- World: the canonical upright mocap frame of :mod:`meva.motion.clip` (+Y up, ground y = 0,
  metres).
- Camera: the OpenCV convention, +X right, **+Y down**, +Z along the optical axis; a camera pose is
  the world→camera map ``x_cam = R @ x_world + t``. Because +Y points down, an upright person's
  camera-frame root orientation is roughly a 180° turn about x away from its mocap-frame one —
  the gap MEVA's random-root (RR) augmentation closes.
- Pixels: ``u = f·x/z + cx``, ``v = f·y/z + cy`` with the principal point at the image centre.
- Crops: a square bounding box ``(cx, cy, w, h)`` in pixels (``w = h``); crop-normalised
  keypoints are ``2·(p − c)/side`` so the crop spans [−1, 1], exactly VIBE's mapping into the
  224-pixel crop followed by ``2·x/224 − 1``.
- Weak perspective (MEVA_REFERENCE §3.8): the network's camera ``(s, tx, ty)`` stands for a
  translation ``(tx, ty, 2·5000/(224·s))`` and a 5000-pixel focal length on the 224 crop.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch

from meva.geometry.rotations import aa_to_rotmat, rotmat_to_aa

__all__ = [
    "CROP_SIZE",
    "WEAK_FOCAL_LENGTH",
    "CameraIntrinsics",
    "CameraPlacement",
    "CameraTrack",
    "bbox_from_keypoints",
    "camera_track",
    "fit_weak_perspective",
    "look_at",
    "normalize_to_crop",
    "project_points",
    "smpl_to_camera",
    "weak_perspective_project",
]

# SPIN/VIBE's crop size (pixels) and the focal length of their weak-perspective camera.
CROP_SIZE = 224.0
WEAK_FOCAL_LENGTH = 5000.0
# Points closer to the camera than this (metres) cannot be projected meaningfully.
_MIN_DEPTH = 0.05
_WORLD_UP = np.array([0.0, 1.0, 0.0])


@dataclass(frozen=True)
class CameraIntrinsics:
    """A pinhole camera: focal length and image size in pixels; principal point at the centre."""

    focal_px: float
    width: int
    height: int

    def __post_init__(self) -> None:
        if not self.focal_px > 0:
            raise ValueError(f"focal_px: expected a positive focal length, got {self.focal_px}")
        if self.width <= 0 or self.height <= 0:
            raise ValueError(
                f"image size: expected positive pixels, got {self.width}×{self.height}"
            )

    @property
    def matrix(self) -> np.ndarray:
        """The 3×3 calibration matrix K."""
        return np.array(
            [
                [self.focal_px, 0.0, self.width / 2.0],
                [0.0, self.focal_px, self.height / 2.0],
                [0.0, 0.0, 1.0],
            ]
        )


@dataclass(frozen=True)
class CameraPlacement:
    """Where a simulated camera stands relative to the filmed subject.

    ``distance`` (m, horizontal) from the look-at target, ``height`` (m above the ground),
    ``heading`` (rad, about world +Y, 0 = camera on the +Z side of the target), ``pan_rate``
    (rad/s: the camera orbits the target at this rate). ``follow``: the target is the subject's
    root smoothed with time constant ``follow_seconds`` (a handheld camera walking with the
    subject, as in 3DPW), standing back by the subject's largest lead over the smoothed target
    towards the camera; otherwise the camera stands still and aims at the mean root, pushed back
    by the trajectory's radius (a studio camera). Either way the root stays at least
    ``distance`` in front of the camera, and the margin is constant per sequence, so the camera
    path stays smooth.
    """

    distance: float
    height: float
    heading: float
    pan_rate: float = 0.0
    follow: bool = False
    follow_seconds: float = 1.0

    def __post_init__(self) -> None:
        if not self.distance > 0:
            raise ValueError(
                f"distance: expected a positive distance in metres, got {self.distance}"
            )
        if not self.follow_seconds > 0:
            raise ValueError(f"follow_seconds: expected > 0, got {self.follow_seconds}")


@dataclass(frozen=True)
class CameraTrack:
    """A camera over time: world→camera ``rotation`` (T, 3, 3), ``translation`` (T, 3) in metres."""

    rotation: np.ndarray
    translation: np.ndarray
    intrinsics: CameraIntrinsics

    def __post_init__(self) -> None:
        T = self.rotation.shape[0]
        if self.rotation.shape != (T, 3, 3) or self.translation.shape != (T, 3):
            raise ValueError(
                "camera track: expected rotation (T, 3, 3) and translation (T, 3), got "
                f"{self.rotation.shape} and {self.translation.shape}"
            )

    @property
    def num_frames(self) -> int:
        """Number of frames T."""
        return int(self.rotation.shape[0])

    def world_to_camera(self, points: np.ndarray) -> np.ndarray:
        """World points (T, ..., 3) → camera-frame points (T, ..., 3), metres."""
        points = np.asarray(points, dtype=np.float64)
        if points.shape[0] != self.num_frames or points.shape[-1] != 3:
            raise ValueError(
                f"points: expected shape ({self.num_frames}, ..., 3), got {points.shape}"
            )
        flat = points.reshape(self.num_frames, -1, 3)
        cam = np.einsum("tij,tnj->tni", self.rotation, flat) + self.translation[:, None, :]
        return cam.reshape(points.shape)

    @property
    def centres(self) -> np.ndarray:
        """Camera centres in the world frame (T, 3): ``−Rᵀ t``."""
        return -np.einsum("tji,tj->ti", self.rotation, self.translation)


def look_at(position: np.ndarray, target: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """World→camera (R, t) of OpenCV cameras at ``position`` (..., 3) aiming at ``target`` (..., 3).

    The camera's +Z points at the target, its +Y (down) lies in the vertical plane through the
    optical axis, so the horizon stays level. Raises when a camera would look straight up or down.
    """
    position = np.asarray(position, dtype=np.float64)
    target = np.asarray(target, dtype=np.float64)
    forward = target - position
    norm = np.linalg.norm(forward, axis=-1, keepdims=True)
    if (norm < 1e-9).any():
        raise ValueError("look_at: camera position coincides with its target")
    z_axis = forward / norm
    x_axis = np.cross(-_WORLD_UP, z_axis)
    x_norm = np.linalg.norm(x_axis, axis=-1, keepdims=True)
    if (x_norm < 1e-6).any():
        raise ValueError("look_at: the camera looks straight up or down (no level horizon)")
    x_axis = x_axis / x_norm
    y_axis = np.cross(z_axis, x_axis)
    R = np.stack([x_axis, y_axis, z_axis], axis=-2)
    t = -np.einsum("...ij,...j->...i", R, position)
    return R, t


def _smooth_path(path: np.ndarray, fps: float, time_constant: float) -> np.ndarray:
    """Causal exponential smoothing of a (T, 3) path: a camera operator lags behind the subject."""
    alpha = 1.0 - np.exp(-1.0 / (fps * time_constant))
    out = np.empty_like(path)
    out[0] = path[0]
    for i in range(1, path.shape[0]):
        out[i] = out[i - 1] + alpha * (path[i] - out[i - 1])
    return out


def camera_track(
    placement: CameraPlacement,
    root_positions: np.ndarray,
    fps: float,
    intrinsics: CameraIntrinsics,
) -> CameraTrack:
    """Film a subject whose root (pelvis) follows ``root_positions`` (T, 3), world frame, metres.

    The camera aims at the (smoothed or mean) root at the root's own height, orbiting at
    ``placement.pan_rate``; see :class:`CameraPlacement` for the two modes.
    """
    root = np.asarray(root_positions, dtype=np.float64)
    if root.ndim != 2 or root.shape[1] != 3 or root.shape[0] == 0:
        raise ValueError(f"root_positions: expected shape (T, 3) with T ≥ 1, got {root.shape}")
    if not fps > 0:
        raise ValueError(f"fps: expected a positive frame rate, got {fps}")
    T = root.shape[0]
    heading = placement.heading + placement.pan_rate * np.arange(T) / fps
    direction = np.stack([np.sin(heading), np.zeros(T), np.cos(heading)], axis=1)
    if placement.follow:
        target = _smooth_path(root, fps, placement.follow_seconds)
        # The subject may run ahead of the lagging target towards the camera: stand back by the
        # largest such lead, so the root never comes closer than `distance` along the view.
        lead = np.einsum("ti,ti->t", root - target, direction)
        margin = max(0.0, float(lead.max()))
    else:
        target = np.repeat(root.mean(axis=0, keepdims=True), T, axis=0)
        margin = float(np.linalg.norm((root - target)[:, [0, 2]], axis=1).max())
    position = target + (placement.distance + margin) * direction
    position[:, 1] = placement.height
    R, t = look_at(position, target)
    return CameraTrack(rotation=R, translation=t, intrinsics=intrinsics)


def smpl_to_camera(
    root_aa: np.ndarray,
    trans: np.ndarray,
    pelvis_rest: np.ndarray,
    rotation: np.ndarray,
    translation: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    """World-frame SMPL root ``root_aa`` (T, 3) and ``trans`` (T, 3) → the same in camera frame.

    The camera maps ``x ↦ R x + t`` with ``rotation`` R (T, 3, 3) and ``translation`` t (T, 3)
    (e.g. a :class:`CameraTrack`'s, or 3DPW's ``cam_poses``). SMPL rotates the body about its rest
    pelvis ``J0 = pelvis_rest`` (3,) (which depends on the shape) and then adds ``trans``, so a
    posed point is ``R_root (x − J0) + J0 + trans``; in the camera it is the same with root
    ``R·R_root`` and ``trans_cam = R (J0 + trans) + t − J0``. The body model evaluated with these
    reproduces the camera-frame joints exactly.
    """
    root_aa = np.asarray(root_aa, dtype=np.float64)
    trans = np.asarray(trans, dtype=np.float64)
    J0 = np.asarray(pelvis_rest, dtype=np.float64)
    R = np.asarray(rotation, dtype=np.float64)
    t = np.asarray(translation, dtype=np.float64)
    T = root_aa.shape[0]
    if root_aa.shape != (T, 3) or trans.shape != (T, 3):
        raise ValueError(
            f"root_aa/trans: expected shape (T, 3) each, got {root_aa.shape} and {trans.shape}"
        )
    if R.shape != (T, 3, 3) or t.shape != (T, 3):
        raise ValueError(
            f"rotation/translation: expected ({T}, 3, 3) and ({T}, 3), got {R.shape} and {t.shape}"
        )
    if J0.shape != (3,):
        raise ValueError(f"pelvis_rest: expected shape (3,), got {J0.shape}")
    R_root = aa_to_rotmat(torch.from_numpy(root_aa)).numpy()
    R_cam = np.einsum("tij,tjk->tik", R, R_root)
    root_cam = rotmat_to_aa(torch.from_numpy(R_cam)).numpy()
    trans_cam = np.einsum("tij,tj->ti", R, J0 + trans) + t - J0
    return root_cam, trans_cam


def project_points(points_cam: np.ndarray, intrinsics: CameraIntrinsics) -> np.ndarray:
    """Camera-frame points (..., 3), metres → pixels (..., 2) by perspective projection."""
    points_cam = np.asarray(points_cam, dtype=np.float64)
    if points_cam.shape[-1] != 3:
        raise ValueError(f"points_cam: expected shape (..., 3), got {points_cam.shape}")
    depth = points_cam[..., 2]
    if (depth < _MIN_DEPTH).any():
        raise ValueError(
            f"points_cam: {int((depth < _MIN_DEPTH).sum())} points lie behind or within "
            f"{_MIN_DEPTH} m of the camera (min depth {depth.min():.3f} m)"
        )
    f = intrinsics.focal_px
    u = f * points_cam[..., 0] / depth + intrinsics.width / 2.0
    v = f * points_cam[..., 1] / depth + intrinsics.height / 2.0
    return np.stack([u, v], axis=-1)


def bbox_from_keypoints(
    keypoints: np.ndarray, scale: float = 1.2, confidence: np.ndarray | None = None
) -> np.ndarray:
    """Square boxes around keypoints (T, J, 2) pixels → (T, 4) ``(cx, cy, w, h)`` with ``w = h``.

    The box is centred on the keypoints' extent and its side is the larger extent times
    ``scale`` (VIBE's 1.2). With ``confidence`` (T, J), only keypoints with confidence > 0 count;
    a frame with none raises.
    """
    kp = np.asarray(keypoints, dtype=np.float64)
    if kp.ndim != 3 or kp.shape[-1] != 2:
        raise ValueError(f"keypoints: expected shape (T, J, 2) in pixels, got {kp.shape}")
    if not scale > 0:
        raise ValueError(f"scale: expected a positive box scale, got {scale}")
    if confidence is None:
        visible = np.ones(kp.shape[:2], dtype=bool)
    else:
        visible = np.asarray(confidence) > 0
        if visible.shape != kp.shape[:2]:
            raise ValueError(f"confidence: expected shape {kp.shape[:2]}, got {visible.shape}")
    empty = ~visible.any(axis=1)
    if empty.any():
        raise ValueError(
            f"keypoints: frame {int(np.flatnonzero(empty)[0])} has no visible keypoint for a box"
        )
    lo = np.where(visible[..., None], kp, np.inf).min(axis=1)
    hi = np.where(visible[..., None], kp, -np.inf).max(axis=1)
    centre = (lo + hi) / 2.0
    side = (hi - lo).max(axis=1) * scale
    return np.concatenate([centre, side[:, None], side[:, None]], axis=1)


def normalize_to_crop(keypoints: np.ndarray, bbox: np.ndarray, scale: float = 1.0) -> np.ndarray:
    """Pixel keypoints (..., J, 2) → crop-normalised (..., J, 2): ``2·(p − c)/side``.

    ``bbox`` (..., 4) is ``(cx, cy, w, h)``; the crop is the square of side ``max(w, h)·scale``
    centred on the box, so points inside it land in [−1, 1].
    """
    kp = np.asarray(keypoints, dtype=np.float64)
    box = np.asarray(bbox, dtype=np.float64)
    if kp.shape[-1] != 2 or box.shape[-1] != 4 or kp.shape[:-2] != box.shape[:-1]:
        raise ValueError(
            f"keypoints/bbox: expected (..., J, 2) and (..., 4) with the same leading shape, got "
            f"{kp.shape} and {box.shape}"
        )
    side = np.maximum(box[..., 2], box[..., 3]) * scale
    if (side <= 0).any():
        raise ValueError("bbox: every box needs a positive width or height")
    return 2.0 * (kp - box[..., None, :2]) / side[..., None, None]


def weak_perspective_project(points: torch.Tensor, cam: torch.Tensor) -> torch.Tensor:
    """Project 3D joints (..., J, 3) with weak-perspective cameras (..., 3) ``(s, tx, ty)``.

    As SPIN/VIBE/MEVA: translation ``(tx, ty, 2·5000/(224·s + 1e-9))``, perspective with focal
    length 5000 and principal point 0, divided by 112 → crop-normalised coordinates (..., J, 2).
    """
    if points.shape[-1] != 3 or cam.shape[-1] != 3 or points.shape[:-2] != cam.shape[:-1]:
        raise ValueError(
            f"points/cam: expected (..., J, 3) and (..., 3) with the same leading shape, got "
            f"{tuple(points.shape)} and {tuple(cam.shape)}"
        )
    s, tx, ty = cam[..., 0], cam[..., 1], cam[..., 2]
    tz = 2.0 * WEAK_FOCAL_LENGTH / (CROP_SIZE * s + 1e-9)
    translation = torch.stack([tx, ty, tz], dim=-1)[..., None, :]
    p = points + translation
    xy = WEAK_FOCAL_LENGTH * p[..., :2] / p[..., 2:3]
    return xy / (CROP_SIZE / 2.0)


def fit_weak_perspective(
    points: np.ndarray, keypoints: np.ndarray, confidence: np.ndarray | None = None
) -> np.ndarray:
    """Least-squares weak-perspective camera ``(s, tx, ty)`` per frame (T, 3).

    Fits crop-normalised ``keypoints`` (T, J, 2) ≈ ``s·(X + tx), s·(Y + ty)`` to camera-frame
    ``points`` (T, J, 3) (the large-focal limit of :func:`weak_perspective_project`), weighted by
    ``confidence`` (T, J). Gives the ground-truth camera a regressor's ``cam`` should match.
    """
    X = np.asarray(points, dtype=np.float64)
    kp = np.asarray(keypoints, dtype=np.float64)
    if X.ndim != 3 or X.shape[-1] != 3 or kp.shape != (*X.shape[:2], 2):
        raise ValueError(
            f"points/keypoints: expected (T, J, 3) and (T, J, 2), got {X.shape} and {kp.shape}"
        )
    w = np.ones(X.shape[:2]) if confidence is None else np.asarray(confidence, dtype=np.float64)
    wsum = w.sum(axis=1, keepdims=True)
    if (wsum <= 0).any():
        raise ValueError("confidence: every frame needs at least one weighted keypoint")
    mean_X = (w[..., None] * X[..., :2]).sum(axis=1) / wsum
    mean_kp = (w[..., None] * kp).sum(axis=1) / wsum
    dX = X[..., :2] - mean_X[:, None]
    dkp = kp - mean_kp[:, None]
    s = (w[..., None] * dX * dkp).sum(axis=(1, 2)) / (w[..., None] * dX**2).sum(axis=(1, 2))
    s = np.maximum(s, 1e-9)
    t = mean_kp / s[:, None] - mean_X
    return np.concatenate([s[:, None], t], axis=1)
