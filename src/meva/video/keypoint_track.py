"""One person's 2D keypoint track from a detector, and the repairs every detector's track gets.

A detector (OpenPose JSON files, :mod:`meva.video.openpose`; the video detector,
:mod:`meva.video.video_detector`) gives, per frame, its own joints (J, 3) — image pixels and a
confidence (0: not detected) — or nothing. :func:`repair_track` turns that into a
:class:`KeypointTrack`, each repair logged: frames before the first and after the last detection
are dropped (their frame ids kept); frames where the person is missing are filled by linear
interpolation between the neighbouring detected frames and flagged in ``filled`` (confidence 0);
a gap longer than ``max_gap`` frames is refused; a joint undetected in a frame gets the position
interpolated from its detected frames, its confidence stays 0.
"""

from __future__ import annotations

import logging
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from meva.video.camera import bbox_from_keypoints

__all__ = ["KeypointTrack", "repair_track"]

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class KeypointTrack:
    """One person's keypoints over consecutive frames: ``keypoints`` (T, 14, 3) common-14 image
    pixels and confidence, ``joints`` (T, J, 3) the detector's own joints, ``bboxes`` (T, 4)
    ``(cx, cy, w, h)`` pixels (square, VIBE's 1.2 scale), ``frame_ids`` (T,), ``filled`` (T,)
    True where the frame was interpolated, ``format`` the detector's joint set (``body25`` /
    ``body25b`` / ``coco18`` / ``blazepose33``)."""

    keypoints: np.ndarray
    joints: np.ndarray
    bboxes: np.ndarray
    frame_ids: np.ndarray
    filled: np.ndarray
    format: str


def _fill(values: np.ndarray, present: np.ndarray) -> np.ndarray:
    """Linear interpolation over time (axis 0) of the frames where ``present`` is False."""
    t = np.arange(len(values))
    flat = values.reshape(len(values), -1)
    out = np.empty_like(flat)
    for c in range(flat.shape[1]):
        out[:, c] = np.interp(t, t[present], flat[present, c])
    return out.reshape(values.shape)


def _joint_fill(joints: np.ndarray) -> np.ndarray:
    """Per joint, interpolate undetected (confidence 0) positions from its detected frames;
    the confidence stays 0 so the model and the plots know."""
    out = joints.copy()
    t = np.arange(len(joints))
    for j in range(joints.shape[1]):
        seen = joints[:, j, 2] > 0
        if seen.any() and not seen.all():
            for c in range(2):
                out[:, j, c] = np.interp(t, t[seen], joints[seen, j, c])
    return out


def repair_track(
    joints: np.ndarray,
    present: np.ndarray,
    to_common14: Callable[[np.ndarray], np.ndarray],
    fmt: str,
    where: str,
    first_frame: int = 0,
    max_gap: int = 10,
    bbox_scale: float = 1.2,
) -> KeypointTrack:
    """The repaired track (module docstring) of ``joints`` (T, J, 3) detected where ``present``
    (T,) is True (at least one frame), frame ``t`` being frame number ``first_frame + t``;
    ``to_common14`` maps (..., J, 3) to (..., 14, 3). Errors and logs name ``where``."""
    count = len(present)
    seen = np.flatnonzero(present)
    lo, hi = int(seen[0]), int(seen[-1]) + 1
    if lo or hi < count:
        log.warning(
            "%s: the person is absent from the first %d and last %d frames; they are "
            "dropped (frame ids kept)",
            where,
            lo,
            count - hi,
        )
    joints, present = joints[lo:hi], present[lo:hi]
    gaps = np.diff(np.flatnonzero(present)) - 1
    if gaps.size and gaps.max() > max_gap:
        start = int(np.flatnonzero(present)[np.argmax(gaps)]) + lo + first_frame + 1
        raise ValueError(
            f"{where}: the person is missing for {int(gaps.max())} consecutive frames from frame "
            f"{start}, more than predict.max_gap={max_gap}; split the sequence or raise max_gap"
        )
    filled = ~present
    if filled.any():
        log.warning(
            "%s: %d missing frames (longest gap %d) filled by linear interpolation and "
            "flagged in 'filled'",
            where,
            int(filled.sum()),
            int(gaps.max()),
        )
        joints = _fill(joints, present)
        joints[filled, :, 2] = 0.0
    joints = _joint_fill(joints)
    common = to_common14(joints)
    visible = joints[..., 2] > 0
    visible[filled] = np.abs(joints[filled, :, :2]).sum(axis=-1) > 0
    bboxes = bbox_from_keypoints(joints[..., :2], bbox_scale, confidence=visible)
    return KeypointTrack(
        keypoints=common,
        joints=joints,
        bboxes=bboxes,
        frame_ids=np.arange(lo, hi) + first_frame,
        filled=filled,
        format=fmt,
    )
