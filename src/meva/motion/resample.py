"""Time resampling of motion clips: slerp on joint rotations, linear on root translation.

A clip sampled at ``fps`` has frame ``k`` at time ``k / fps``. Resampling to ``target_fps`` keeps
the first frame and samples every ``1 / target_fps`` seconds up to the last input frame, so the
output has ``floor((T - 1) * target_fps / fps) + 1`` frames (120 → 30 fps picks every 4th frame
exactly; 30 → 40 fps interpolates). No anti-alias filter is applied: the community's mocap
pipelines subsample the same way. Also used by the FR augmentation (:mod:`meva.motion.augment`).
"""

from __future__ import annotations

import dataclasses

import numpy as np
from scipy.spatial.transform import Rotation

from meva.motion.clip import MotionClip

__all__ = ["resample_clip", "resample_poses", "resample_times"]

# Times within this fraction of a frame of an input sample snap to it (absorbs float error, so
# 120 → 30 fps reproduces every 4th frame bit for bit).
_SNAP = 1e-6


def resample_times(num_frames: int, fps: float, target_fps: float) -> np.ndarray:
    """Fractional input-frame positions (N,) of the output frames, from 0 to ``num_frames - 1``."""
    if num_frames < 1:
        raise ValueError(f"num_frames: expected at least 1 frame, got {num_frames}")
    if not (fps > 0 and target_fps > 0):
        raise ValueError(f"fps and target_fps must be positive, got {fps} and {target_fps}")
    step = fps / target_fps  # input frames per output frame
    count = int(np.floor((num_frames - 1) / step + _SNAP)) + 1
    pos = np.arange(count, dtype=np.float64) * step
    snapped = np.round(pos)
    pos = np.where(np.abs(pos - snapped) < _SNAP, snapped, pos)
    return np.minimum(pos, num_frames - 1)


def resample_poses(
    poses: np.ndarray, trans: np.ndarray, positions: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Sample axis-angle ``poses`` (T, J, 3) and ``trans`` (T, 3) at fractional frame ``positions``.

    Rotations are slerped between the two neighbouring frames along the shortest arc (per
    joint): ``R_lo · exp(f · log(R_lo⁻¹ R_hi))``; translations are interpolated linearly.
    Runs in float64 with scipy's vectorised rotations (no thread pool, cheap on short clips).
    """
    poses = np.asarray(poses, dtype=np.float64)
    num_frames, num_joints = poses.shape[0], poses.shape[1]
    lo = np.clip(np.floor(positions).astype(np.int64), 0, num_frames - 1)
    hi = np.minimum(lo + 1, num_frames - 1)
    frac = positions - lo
    r_lo = Rotation.from_rotvec(poses[lo].reshape(-1, 3))
    r_hi = Rotation.from_rotvec(poses[hi].reshape(-1, 3))
    step = (r_lo.inv() * r_hi).as_rotvec() * np.repeat(frac, num_joints)[:, None]
    out = (r_lo * Rotation.from_rotvec(step)).as_rotvec().reshape(len(positions), num_joints, 3)
    trans = np.asarray(trans, dtype=np.float64)
    out_trans = trans[lo] * (1.0 - frac)[:, None] + trans[hi] * frac[:, None]
    return out, out_trans


def resample_clip(clip: MotionClip, target_fps: float) -> MotionClip:
    """Return ``clip`` resampled to ``target_fps`` (a new clip; the input is not modified).

    Frames that fall on input samples are copied exactly; the others are slerped.
    """
    if not target_fps > 0:
        raise ValueError(f"target_fps: expected a positive frame rate, got {target_fps}")
    if np.isclose(clip.fps, target_fps, rtol=1e-9, atol=0.0):
        return dataclasses.replace(clip, fps=float(target_fps))
    positions = resample_times(clip.num_frames, clip.fps, target_fps)
    exact = np.all(positions == np.round(positions))
    if exact:
        idx = positions.astype(np.int64)
        poses, trans = clip.poses[idx], clip.trans[idx]
    else:
        poses, trans = resample_poses(clip.poses, clip.trans, positions)
    return dataclasses.replace(clip, poses=poses, trans=trans, fps=float(target_fps))
