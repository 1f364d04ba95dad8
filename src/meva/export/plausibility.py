"""Measures of a prediction that need no 3D reference: is it one body, does it agree with the 2D,
does it stand on the ground, does it move smoothly (issue #31, point 3).

Real video comes without ground truth, and a good 2D fit (the reprojection error) says little
about depth: these measures flag 3D that cannot be a person filmed. Every one reads the predicted
joints in metres; :func:`plausibility` returns them as one flat mapping for ``metrics.json``:

- **bone lengths** (``bone_cv_median``, ``bone_cv_max``, ``bone_std_mm_max``): per SMPL-24 bone
  (joint to parent), its length's coefficient of variation (std / mean) over the clip, the median
  and the maximum over the 23 bones, and the largest standard deviation in mm. A person's bones
  keep their length; per-frame shape estimates make them breathe.
- **left/right agreement with the 2D** (``lr_swap_fraction``, ``lr_pairs``): for the six
  left/right pairs of common-14 (ankles, knees, hips, wrists, elbows, shoulders), in every frame
  where both detections of a pair are confident, whether the projected prediction fits them
  better with the pair exchanged and points the other way (its right → left vector against the
  detections'); the share of such (frame, pair) cases, of ``lr_pairs``. Without the direction
  test a pair predicted narrower than detected, such as the body's hip joints inside a
  detector's hips, counted as exchanged whenever it was shifted by half the detected width.
- **ground** (``ground_penetration_fraction``, ``ground_penetration_mm_mean``,
  ``foot_contact_fraction``, ``foot_skate_mm_per_frame``), in the camera frame (joints +
  translation). Up is the clip's mean pelvis → neck direction; the ground is the plane normal to
  it at the 5th percentile of the lowest foot joint's height (ankles and feet). A frame
  *penetrates* when its lowest foot joint is more than ``penetration_tolerance_m`` below the
  ground (the mean depth of those frames is given); a foot is *in contact* within
  ``contact_m`` of it, and skates by its speed along the ground while in contact in consecutive
  frames (the median, mm/frame).
- **acceleration** (``accel_mm_per_frame2``, ``accel_m_per_s2``): the mean norm of the second
  difference of the pelvis-centred common-14 joints, per frame² and per s².

Shapes: ``joints_smpl24`` (T, 24, 3), ``joints_common14`` (T, 14, 3), ``translation`` (T, 3),
all in metres; ``predicted_2d`` (T, 14, 2) and ``detected_2d`` (T, 14, 3: x, y, confidence) in
the same image units (pixels).
"""

from __future__ import annotations

import math

import numpy as np

from meva.geometry.joints import COMMON14_MIRROR, COMMON14_PELVIS, SMPL_PARENTS

__all__ = [
    "acceleration",
    "bone_lengths",
    "ground_contact",
    "left_right_agreement",
    "plausibility",
]

# common-14 left/right pairs (right index first): ankles, knees, hips, wrists, elbows, shoulders.
_LR_PAIRS = tuple((i, COMMON14_MIRROR[i]) for i in (0, 1, 2, 6, 7, 8))
_FOOT_JOINTS = (7, 8, 10, 11)  # SMPL-24 l_ankle, r_ankle, l_foot, r_foot
_LEFT_FOOT, _RIGHT_FOOT = (7, 10), (8, 11)
_NECK = 12  # SMPL-24 neck


def _frames(x: np.ndarray, name: str, joints: int, dims: int) -> np.ndarray:
    x = np.asarray(x, dtype=np.float64)
    if x.ndim != 3 or x.shape[1:] != (joints, dims) or len(x) < 1:
        raise ValueError(f"{name}: expected (T, {joints}, {dims}), got {x.shape}")
    return x


def bone_lengths(joints_smpl24: np.ndarray) -> dict[str, float]:
    """Coefficient of variation of each SMPL-24 bone's length over the clip (module doc)."""
    joints = _frames(joints_smpl24, "joints_smpl24", 24, 3)
    children = [j for j, p in enumerate(SMPL_PARENTS) if p >= 0]
    parents = [SMPL_PARENTS[j] for j in children]
    lengths = np.linalg.norm(joints[:, children] - joints[:, parents], axis=-1)  # (T, 23)
    std = lengths.std(axis=0)
    cv = std / np.maximum(lengths.mean(axis=0), 1e-9)
    return {"bone_cv_median": float(np.median(cv)), "bone_cv_max": float(cv.max()),
            "bone_std_mm_max": float(1000 * std.max())}  # fmt: skip


def left_right_agreement(
    predicted_2d: np.ndarray, detected_2d: np.ndarray, min_confidence: float = 0.3
) -> dict[str, float]:
    """Share of confident (frame, left/right pair) cases where the prediction fits the 2D
    better with the pair exchanged (module doc); NaN share with no such case."""
    pred = _frames(predicted_2d, "predicted_2d", 14, 2)
    det = _frames(detected_2d, "detected_2d", 14, 3)
    if len(pred) != len(det):
        raise ValueError(f"predicted_2d has {len(pred)} frames, detected_2d {len(det)}")
    swapped = seen = 0
    for right, left in _LR_PAIRS:
        ok = (det[:, right, 2] >= min_confidence) & (det[:, left, 2] >= min_confidence)
        d = det[ok][:, :, :2]
        p = pred[ok]
        as_is = (np.linalg.norm(p[:, right] - d[:, right], axis=-1)
                 + np.linalg.norm(p[:, left] - d[:, left], axis=-1))  # fmt: skip
        exchanged = (np.linalg.norm(p[:, right] - d[:, left], axis=-1)
                     + np.linalg.norm(p[:, left] - d[:, right], axis=-1))  # fmt: skip
        # And the pair points the other way: a pair predicted narrower than detected (the
        # body's hip joints inside a detector's hips) may fit better exchanged without a swap.
        reversed_ = np.einsum("ti,ti->t", p[:, left] - p[:, right], d[:, left] - d[:, right]) < 0
        swapped += int(((exchanged < as_is) & reversed_).sum())
        seen += int(ok.sum())
    return {"lr_swap_fraction": swapped / seen if seen else float("nan"), "lr_pairs": seen}


def ground_contact(
    joints_smpl24: np.ndarray,
    translation: np.ndarray,
    contact_m: float = 0.05,
    penetration_tolerance_m: float = 0.02,
    ground_percentile: float = 5.0,
) -> dict[str, float]:
    """Ground penetration, foot contact and foot skating in the camera frame (module doc)."""
    joints = _frames(joints_smpl24, "joints_smpl24", 24, 3)
    translation = np.asarray(translation, dtype=np.float64)
    if translation.shape != (len(joints), 3):
        raise ValueError(f"translation: expected ({len(joints)}, 3), got {translation.shape}")
    world = joints + translation[:, None]
    up = (world[:, _NECK] - world[:, 0]).mean(axis=0)
    up /= max(float(np.linalg.norm(up)), 1e-9)
    height = world @ up  # (T, 24) along up
    lowest = height[:, list(_FOOT_JOINTS)].min(axis=1)
    ground = float(np.percentile(lowest, ground_percentile))
    below = ground - lowest
    penetrating = below > penetration_tolerance_m
    skates, contacts = [], 0
    for foot in (_LEFT_FOOT, _RIGHT_FOOT):
        foot_height = height[:, list(foot)].min(axis=1)
        contact = foot_height - ground < contact_m
        contacts += int(contact.sum())
        position = world[:, list(foot)].mean(axis=1)
        along = position - (position @ up)[:, None] * up  # projected onto the ground plane
        both = contact[1:] & contact[:-1]
        skates.extend(1000 * np.linalg.norm(np.diff(along, axis=0), axis=-1)[both])
    return {
        "ground_penetration_fraction": float(penetrating.mean()),
        "ground_penetration_mm_mean": float(1000 * below[penetrating].mean())
        if penetrating.any() else 0.0,
        "foot_contact_fraction": contacts / (2 * len(joints)),
        "foot_skate_mm_per_frame": float(np.median(skates)) if skates else float("nan"),
    }  # fmt: skip


def acceleration(joints_common14: np.ndarray, fps: float) -> dict[str, float]:
    """Mean acceleration of the pelvis-centred common-14 joints, mm/frame² and m/s²."""
    joints = _frames(joints_common14, "joints_common14", 14, 3)
    if len(joints) < 3:
        return {"accel_mm_per_frame2": float("nan"), "accel_m_per_s2": float("nan")}
    centred = joints - joints[:, list(COMMON14_PELVIS)].mean(axis=1, keepdims=True)
    accel = np.linalg.norm(np.diff(centred, n=2, axis=0), axis=-1).mean()
    return {"accel_mm_per_frame2": float(1000 * accel), "accel_m_per_s2": float(accel * fps**2)}


def plausibility(
    joints_smpl24: np.ndarray,
    joints_common14: np.ndarray,
    translation: np.ndarray,
    fps: float,
    predicted_2d: np.ndarray | None = None,
    detected_2d: np.ndarray | None = None,
) -> dict[str, float | None]:
    """Every measure of the module docstring (the left/right agreement only with 2D
    detections), as one mapping; a measure without a value here is None."""
    out = {**bone_lengths(joints_smpl24), **ground_contact(joints_smpl24, translation),
           **acceleration(joints_common14, fps)}  # fmt: skip
    if predicted_2d is not None and detected_2d is not None:
        out.update(left_right_agreement(predicted_2d, detected_2d))
    # Undefined measures (no confident pair, no contact, under 3 frames) are None (JSON null).
    return {k: None if isinstance(v, float) and math.isnan(v) else v for k, v in out.items()}
