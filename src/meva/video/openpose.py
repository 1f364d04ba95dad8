"""OpenPose JSON keypoints (one file per frame) → one person's common-14 track with boxes.

OpenPose writes ``<name>_<frame>_keypoints.json`` (or any name sorting in frame order) with
``people[i].pose_keypoints_2d``, a flat list ``x, y, c`` per keypoint in image pixels (``c`` = 0:
not detected). The joint set is told apart by the keypoint count: 18 is COCO-18, 25 is BODY_25
or BODY_25B — the two 25-point sets are separated by where joint 8 lies (BODY_25's ``MidHip`` is
the midpoint of its hips, joints 9 and 12; BODY_25B's joint 8 is the right elbow), or named with
``keypoint_format``. Joints map to common-14 by name (:data:`OPENPOSE_NAMES`; BODY_25B's neck is
its shoulders' midpoint, BODY_25's definition); a common joint the set lacks (the head top of
BODY_25 and COCO-18) gets confidence 0.

Repairs, each logged: with several people in a frame the **largest track** is kept (people are
linked frame to frame by the nearest box centre; the track covering the most box area wins);
frames where the person is missing (no file for a frame number, no person, no confident joint)
are filled by linear interpolation between the neighbouring detected frames and flagged in
``filled``; a gap longer than ``max_gap`` frames is refused (the repairs of every detector's
track, :func:`meva.video.keypoint_track.repair_track`).
"""

from __future__ import annotations

import json
import logging
import re
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from meva.geometry.joints import COMMON14_NAMES
from meva.video.keypoint_track import KeypointTrack, repair_track

__all__ = ["OPENPOSE_NAMES", "KeypointTrack", "detect_format", "read_openpose_folder"]

log = logging.getLogger(__name__)

# The joint sets in OpenPose's output order. COCO-18 and BODY_25 list the same body joints
# (BODY_25 adds MidHip after LWrist and six foot points); BODY_25B orders left before right.
_COCO18 = (
    "Nose", "Neck", "RShoulder", "RElbow", "RWrist", "LShoulder", "LElbow", "LWrist",
    "RHip", "RKnee", "RAnkle", "LHip", "LKnee", "LAnkle", "REye", "LEye", "REar", "LEar",
)  # fmt: skip
_FEET = ("LBigToe", "LSmallToe", "LHeel", "RBigToe", "RSmallToe", "RHeel")
_BODY25 = (*_COCO18[:8], "MidHip", *_COCO18[8:], *_FEET)
_BODY25B = (
    "Nose", "LEye", "REye", "LEar", "REar", "LShoulder", "RShoulder", "LElbow", "RElbow",
    "LWrist", "RWrist", "LHip", "RHip", "LKnee", "RKnee", "LAnkle", "RAnkle", "UpperNeck",
    "HeadTop", *_FEET,
)  # fmt: skip
OPENPOSE_NAMES: dict[str, tuple[str, ...]] = {
    "body25": _BODY25,
    "body25b": _BODY25B,
    "coco18": _COCO18,
}

# Common-14 name → OpenPose name. BODY_25B has no base-of-neck joint (its UpperNeck sits under
# the chin): its neck is the midpoint of the shoulders, which is how BODY_25 / COCO's Neck is
# defined and where the common-14 neck (SMPL's neck joint) lies.
_TO_COMMON = {
    "rankle": "RAnkle",
    "rknee": "RKnee",
    "rhip": "RHip",
    "lhip": "LHip",
    "lknee": "LKnee",
    "lankle": "LAnkle",
    "rwrist": "RWrist",
    "relbow": "RElbow",
    "rshoulder": "RShoulder",
    "lshoulder": "LShoulder",
    "lelbow": "LElbow",
    "lwrist": "LWrist",
    "neck": "Neck",
    "headtop": "HeadTop",
}
# BODY_25 if joint 8 lies within this fraction of the keypoints' extent from the hips' midpoint
# (median over frames); BODY_25B's joint 8, the right elbow, is far from it.
_MIDHIP_TOLERANCE = 0.1
_FRAME_NUMBER = re.compile(r"(\d+)(?!.*\d)")


def detect_format(joints: np.ndarray, where: str) -> str:
    """The OpenPose set of detections (N, J, 3): 18 → ``coco18``; 25 → ``body25`` when joint 8
    is the midpoint of joints 9 and 12 (BODY_25's MidHip), else ``body25b``."""
    count = joints.shape[1]
    if count == 18:
        return "coco18"
    if count != 25:
        raise ValueError(
            f"{where}: {count} keypoints per person; expected 25 (BODY_25, BODY_25B) or 18 "
            "(COCO-18)"
        )
    seen = (joints[:, [8, 9, 12], 2] > 0).all(axis=1)
    if not seen.any():
        raise ValueError(
            f"{where}: cannot tell BODY_25 from BODY_25B (joints 8, 9, 12 never all "
            "detected); set predict.keypoint_format"
        )
    kp = joints[seen, :, :2]
    size = np.linalg.norm(kp.max(axis=1) - kp.min(axis=1), axis=-1)
    offset = np.linalg.norm(kp[:, 8] - (kp[:, 9] + kp[:, 12]) / 2, axis=-1)
    return "body25" if np.median(offset / np.maximum(size, 1e-6)) < _MIDHIP_TOLERANCE else "body25b"


def to_common14(joints: np.ndarray, fmt: str) -> np.ndarray:
    """Detections (..., J, 3) in OpenPose set ``fmt`` → common-14 (..., 14, 3) by name (the neck
    of a set without one: the shoulders' midpoint); a joint the set lacks is zero (confidence 0)."""
    names = OPENPOSE_NAMES[fmt]
    out = np.zeros((*joints.shape[:-2], len(COMMON14_NAMES), 3), dtype=np.float64)
    for k, common in enumerate(COMMON14_NAMES):
        source = _TO_COMMON[common]
        if source in names:
            out[..., k, :] = joints[..., names.index(source), :]
    if "Neck" not in names:
        left, right = (
            joints[..., names.index("LShoulder"), :],
            joints[..., names.index("RShoulder"), :],
        )
        neck = out[..., COMMON14_NAMES.index("neck"), :]
        neck[..., :2] = (left[..., :2] + right[..., :2]) / 2
        neck[..., 2] = np.minimum(left[..., 2], right[..., 2])
    return out


def _frame_number(path: Path, fallback: int) -> int:
    match = _FRAME_NUMBER.search(path.stem)
    return int(match.group(1)) if match else fallback


def _read_people(path: Path) -> list[np.ndarray]:
    """The ``pose_keypoints_2d`` of every person in one file, each (J, 3)."""
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (UnicodeDecodeError, json.JSONDecodeError) as err:
        raise ValueError(f"{path}: not an OpenPose JSON file ({err})") from None
    if not isinstance(data, dict) or not isinstance(data.get("people"), list):
        raise ValueError(f"{path}: not an OpenPose JSON file (no 'people' list)")
    people = []
    for i, person in enumerate(data["people"]):
        flat = np.asarray(person.get("pose_keypoints_2d", []), dtype=np.float64)
        if flat.size == 0:
            continue
        if flat.size % 3:
            raise ValueError(
                f"{path}: person {i}: pose_keypoints_2d has {flat.size} values, "
                "not a multiple of 3 (x, y, confidence)"
            )
        people.append(flat.reshape(-1, 3))
    return people


def _box(person: np.ndarray) -> tuple[np.ndarray, float] | None:
    """Centre (2,) and area of the confident keypoints' extent, or None when none is confident."""
    seen = person[person[:, 2] > 0, :2]
    if len(seen) < 2:
        return None
    lo, hi = seen.min(axis=0), seen.max(axis=0)
    return (lo + hi) / 2, float(np.prod(np.maximum(hi - lo, 1.0)))


def _tracks(frames: Sequence[list[np.ndarray]]) -> list[dict[int, np.ndarray]]:
    """Link people frame to frame by the nearest box centre (within a box diagonal)."""
    tracks: list[dict[int, np.ndarray]] = []
    last: list[tuple[int, np.ndarray, float]] = []  # (track, centre, diagonal)
    for t, people in enumerate(frames):
        boxes = [(p, _box(p)) for p in people]
        boxes = [(p, b) for p, b in boxes if b is not None]
        taken: set[int] = set()
        current = []
        for person, (centre, area) in sorted(boxes, key=lambda pb: -pb[1][1]):
            options = [
                (float(np.linalg.norm(centre - c)), k)
                for k, c, d in last
                if k not in taken and np.linalg.norm(centre - c) < d
            ]
            if options:
                k = min(options)[1]
            else:
                k = len(tracks)
                tracks.append({})
            taken.add(k)
            tracks[k][t] = person
            current.append((k, centre, 2.0 * np.sqrt(area)))
        last = current or last
    return tracks


def _area(track: dict[int, np.ndarray]) -> float:
    return sum(_box(p)[1] for p in track.values())  # type: ignore[index]


def read_openpose_folder(
    folder: str | Path, keypoint_format: str = "auto", max_gap: int = 10, bbox_scale: float = 1.2
) -> KeypointTrack:
    """Read a folder of OpenPose JSON files (sorted by the last number in their names, the frame
    number) as the largest person's track. See the module docstring for the repairs; errors name
    the folder or file and what was expected."""
    folder = Path(folder)
    files = sorted(folder.glob("*.json"))
    if not files:
        raise ValueError(f"{folder}: no OpenPose *.json files in the folder")
    numbers = [_frame_number(p, i) for i, p in enumerate(files)]
    order = np.argsort(numbers, kind="stable")
    files, numbers = [files[i] for i in order], [numbers[i] for i in order]
    if len(set(numbers)) != len(numbers):
        raise ValueError(f"{folder}: two files carry the same frame number")
    first, count = numbers[0], numbers[-1] - numbers[0] + 1
    frames: list[list[np.ndarray]] = [[] for _ in range(count)]
    for path, number in zip(files, numbers, strict=True):
        frames[number - first] = _read_people(path)
    if len(files) < count:
        log.warning(
            "%s: %d frame numbers between %d and %d have no file",
            folder,
            count - len(files),
            first,
            numbers[-1],
        )
    counts = {len(p) for people in frames for p in people}
    if not counts:
        raise ValueError(f"{folder}: no person detected in any of the {len(files)} files")
    if len(counts) > 1:
        raise ValueError(f"{folder}: people with different keypoint counts {sorted(counts)}")
    tracks = _tracks(frames)
    if len(tracks) > 1:
        areas = [_area(tr) for tr in tracks]
        best = int(np.argmax(areas))
        log.info(
            "%s: %d people tracks; keeping the largest (track %d: %d frames, %.0f%% of the "
            "box area)",
            folder,
            len(tracks),
            best,
            len(tracks[best]),
            100 * areas[best] / sum(areas),
        )
    else:
        best = 0
    track = tracks[best]
    joints = np.zeros((count, next(iter(counts)), 3))
    present = np.zeros(count, dtype=bool)
    for t, person in track.items():
        joints[t], present[t] = person, True
    fmt = (
        detect_format(joints[present], str(folder))
        if keypoint_format == "auto"
        else keypoint_format
    )
    if fmt not in OPENPOSE_NAMES:
        raise ValueError(
            f"predict.keypoint_format: expected auto or one of "
            f"{sorted(OPENPOSE_NAMES)}, got {keypoint_format!r}"
        )
    if len(OPENPOSE_NAMES[fmt]) != joints.shape[1]:
        raise ValueError(
            f"{folder}: {joints.shape[1]} keypoints per person, but "
            f"keypoint_format={fmt} has {len(OPENPOSE_NAMES[fmt])}"
        )
    track = repair_track(
        joints,
        present,
        lambda j: to_common14(j, fmt),
        fmt,
        str(folder),
        first_frame=first,
        max_gap=max_gap,
        bbox_scale=bbox_scale,
    )
    log.info(
        "%s: %d frames of OpenPose %s keypoints (%d files)",
        folder,
        len(track.frame_ids),
        fmt,
        len(files),
    )
    return track
