"""The offline 2D detector of video inputs: MediaPipe's legacy pose solution → common-14 track.

Needs the optional extra ``pip install -e '.[video]'`` (``mediapipe==0.10.21``, which brings
OpenCV as ``opencv-contrib-python``); both are imported only when a video is read, and without
them :func:`load_mediapipe` refuses with the install hint. Only the **full** landmark model
(``model_complexity=1``) is used: it ships inside the wheel
(``mediapipe/modules/pose_landmark/pose_landmark_full.tflite``, checked before use), whereas the
lite (0) and heavy (2) models are downloaded by MediaPipe at run time, so they are never asked for.
Nothing is downloaded.

Conventions:

- Frames are read in order by OpenCV (its container orientation applied), converted BGR → RGB and
  tracked by ``mediapipe.solutions.pose.Pose(static_image_mode=False)`` (one person).
- BlazePose gives 33 landmarks (:data:`BLAZEPOSE_NAMES`, MediaPipe's ``PoseLandmark`` order;
  ``left`` is the person's left, as OpenPose's ``L``), ``x``, ``y`` normalised to the image width
  and height, and a ``visibility`` in [0, 1]. :func:`landmarks_to_pixels` turns them into pixels
  and a confidence: the visibility where it is at least ``min_visibility`` (0.5, MediaPipe's own
  drawing threshold), else 0 (not detected).
- :func:`blazepose_to_common14` maps by name: ankles, knees, hips, wrists, elbows and shoulders
  directly; the neck is the shoulders' midpoint (as for OpenPose BODY_25B); BlazePose has no head
  top, so it is approximated as the ears' midpoint moved away from the neck by
  :data:`HEADTOP_ABOVE_EARS` (0.6) of the neck → ears vector (adult proportions: the ears sit
  about 13 cm under the head top and 22 cm above the shoulder joints). Derived joints take the
  smallest confidence of the joints they come from.
- A frame without a detection (or with fewer than two confident landmarks) is a missing frame:
  filled and flagged by :func:`meva.video.keypoint_track.repair_track`, as in the OpenPose path.
- The frame rate is the container's (``CAP_PROP_FPS``), None when it states none.
"""

from __future__ import annotations

import logging
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from types import ModuleType
from typing import Any

import numpy as np

from meva.geometry.joints import COMMON14_NAMES
from meva.video.keypoint_track import KeypointTrack, repair_track

__all__ = [
    "BLAZEPOSE_NAMES",
    "FULL_MODEL_FILE",
    "HEADTOP_ABOVE_EARS",
    "INSTALL_HINT",
    "MODEL_COMPLEXITY",
    "DetectorNotInstalledError",
    "VideoDetections",
    "blazepose_to_common14",
    "detect_video",
    "landmarks_to_pixels",
    "load_mediapipe",
    "read_video_track",
]

log = logging.getLogger(__name__)

BLAZEPOSE_NAMES: tuple[str, ...] = (
    "nose", "left_eye_inner", "left_eye", "left_eye_outer", "right_eye_inner", "right_eye",
    "right_eye_outer", "left_ear", "right_ear", "mouth_left", "mouth_right", "left_shoulder",
    "right_shoulder", "left_elbow", "right_elbow", "left_wrist", "right_wrist", "left_pinky",
    "right_pinky", "left_index", "right_index", "left_thumb", "right_thumb", "left_hip",
    "right_hip", "left_knee", "right_knee", "left_ankle", "right_ankle", "left_heel",
    "right_heel", "left_foot_index", "right_foot_index",
)  # fmt: skip

# Common-14 name → BlazePose name, for the joints both sets have; neck and head top are derived.
_TO_COMMON = {
    "rankle": "right_ankle",
    "rknee": "right_knee",
    "rhip": "right_hip",
    "lhip": "left_hip",
    "lknee": "left_knee",
    "lankle": "left_ankle",
    "rwrist": "right_wrist",
    "relbow": "right_elbow",
    "rshoulder": "right_shoulder",
    "lshoulder": "left_shoulder",
    "lelbow": "left_elbow",
    "lwrist": "left_wrist",
}
HEADTOP_ABOVE_EARS = 0.6
MIN_VISIBILITY = 0.5
MODEL_COMPLEXITY = 1  # the "full" model, inside the wheel; 0 and 2 download at run time
FULL_MODEL_FILE = "modules/pose_landmark/pose_landmark_full.tflite"  # inside the package
INSTALL_HINT = "pip install -e '.[video]'"
FORMAT = "blazepose33"


class DetectorNotInstalledError(ImportError):
    """The video detector's optional extra (``mediapipe``) is not installed."""


@dataclass(frozen=True)
class VideoDetections:
    """The detector's output on a video: ``joints`` (T, 33, 3) BlazePose landmarks, pixels +
    confidence (zeros where nothing was detected); ``present`` (T,) frames with a detection;
    ``fps`` the container's frame rate (None when it states none); ``image_size`` ``(W, H)``."""

    joints: np.ndarray
    present: np.ndarray
    fps: float | None
    image_size: tuple[int, int]


def blazepose_to_common14(joints: np.ndarray) -> np.ndarray:
    """BlazePose landmarks (..., 33, 3) pixels + confidence → common-14 (..., 14, 3) by name
    (module docstring: the neck is the shoulders' midpoint, the head top extrapolated above the
    ears)."""
    if joints.shape[-2:] != (len(BLAZEPOSE_NAMES), 3):
        raise ValueError(f"BlazePose landmarks must be (..., 33, 3), got {joints.shape}")

    def at(name: str) -> np.ndarray:
        return joints[..., BLAZEPOSE_NAMES.index(name), :]

    def mid(a: np.ndarray, b: np.ndarray) -> np.ndarray:
        return np.concatenate(
            [(a[..., :2] + b[..., :2]) / 2, np.minimum(a[..., 2:], b[..., 2:])], -1
        )

    out = np.zeros((*joints.shape[:-2], len(COMMON14_NAMES), 3), dtype=np.float64)
    for k, common in enumerate(COMMON14_NAMES):
        if common in _TO_COMMON:
            out[..., k, :] = at(_TO_COMMON[common])
    neck = mid(at("left_shoulder"), at("right_shoulder"))
    ears = mid(at("left_ear"), at("right_ear"))
    head = ears.copy()
    head[..., :2] = ears[..., :2] + HEADTOP_ABOVE_EARS * (ears[..., :2] - neck[..., :2])
    head[..., 2] = np.minimum(ears[..., 2], neck[..., 2])
    out[..., COMMON14_NAMES.index("neck"), :] = neck
    out[..., COMMON14_NAMES.index("headtop"), :] = head
    return out


def landmarks_to_pixels(
    landmarks: np.ndarray, image_size: tuple[int, int], min_visibility: float = MIN_VISIBILITY
) -> np.ndarray:
    """Normalised landmarks (..., 33, 4) ``(x, y, z, visibility)`` in an image ``(W, H)`` →
    (..., 33, 3) pixels + confidence (the visibility, 0 below ``min_visibility``)."""
    width, height = image_size
    out = np.empty((*landmarks.shape[:-1], 3), dtype=np.float64)
    out[..., 0] = landmarks[..., 0] * width
    out[..., 1] = landmarks[..., 1] * height
    vis = landmarks[..., 3]
    out[..., 2] = np.where(vis >= min_visibility, vis, 0.0)
    return out


def load_mediapipe(where: str) -> ModuleType:
    """The ``mediapipe`` module, its full pose model checked to be inside the installed package;
    :class:`DetectorNotInstalledError` naming ``where`` and the install command otherwise."""
    try:
        import mediapipe
    except ImportError as err:
        raise DetectorNotInstalledError(
            f"{where}: reading a video needs the optional 2D detector (MediaPipe): install the "
            f"extra with {INSTALL_HINT}, or run OpenPose on the video and pass the folder of its "
            f"JSON files ({err})"
        ) from None
    model = Path(mediapipe.__file__).parent / FULL_MODEL_FILE
    if not model.is_file():
        raise DetectorNotInstalledError(
            f"{where}: the installed mediapipe has no {FULL_MODEL_FILE}; the detector never "
            f"downloads models: reinstall the extra with {INSTALL_HINT} (mediapipe==0.10.21)"
        )
    return mediapipe


def _frames(capture: Any, cv2: ModuleType, max_frames: int | None) -> Iterator[np.ndarray]:
    """The video's frames in order as RGB arrays (H, W, 3), at most ``max_frames``."""
    count = 0
    while max_frames is None or count < max_frames:
        ok, frame = capture.read()
        if not ok:
            return
        count += 1
        yield cv2.cvtColor(frame, cv2.COLOR_BGR2RGB)


def _landmarks(result: Any) -> np.ndarray | None:
    """One frame's (33, 4) ``(x, y, z, visibility)``, or None without a detection."""
    if result.pose_landmarks is None:
        return None
    return np.array([(p.x, p.y, p.z, p.visibility) for p in result.pose_landmarks.landmark])


def detect_video(
    path: str | Path,
    max_frames: int | None = None,
    min_visibility: float = MIN_VISIBILITY,
    where: str | None = None,
) -> VideoDetections:
    """Run the detector on the video at ``path`` (its first ``max_frames`` frames, all by
    default); see the module docstring. Errors name the file (``where``, when given, names it
    in the install hint)."""
    path = Path(path)
    mediapipe = load_mediapipe(where or str(path))
    import cv2  # comes with mediapipe (opencv-contrib-python)

    capture = cv2.VideoCapture(str(path))
    try:
        if not capture.isOpened():
            raise ValueError(f"{path}: OpenCV cannot open the video (unsupported or damaged)")
        rate = float(capture.get(cv2.CAP_PROP_FPS) or 0.0)
        joints, present, size = [], [], None
        with mediapipe.solutions.pose.Pose(
            static_image_mode=False, model_complexity=MODEL_COMPLEXITY
        ) as pose:
            for image in _frames(capture, cv2, max_frames):
                size = (int(image.shape[1]), int(image.shape[0]))
                found = _landmarks(pose.process(image))
                if found is None:
                    joints.append(np.zeros((len(BLAZEPOSE_NAMES), 3)))
                    present.append(False)
                    continue
                pixels = landmarks_to_pixels(found, size, min_visibility)
                joints.append(pixels)
                present.append(int((pixels[:, 2] > 0).sum()) >= 2)
    finally:
        capture.release()
    if size is None:
        raise ValueError(f"{path}: OpenCV read no frame from the video (unsupported or damaged)")
    return VideoDetections(
        joints=np.stack(joints),
        present=np.asarray(present, dtype=bool),
        fps=rate if np.isfinite(rate) and rate > 0 else None,
        image_size=size,
    )


def read_video_track(
    path: str | Path,
    max_gap: int = 10,
    bbox_scale: float = 1.2,
    max_frames: int | None = None,
    where: str | None = None,
) -> tuple[KeypointTrack, VideoDetections]:
    """The detector's common-14 track of the person in the video at ``path``, repaired as an
    OpenPose track is (:func:`meva.video.keypoint_track.repair_track`), and the raw detections
    (frame rate, image size); ``where`` as for :func:`detect_video`."""
    found = detect_video(path, max_frames, where=where)
    frames = len(found.present)
    if not found.present.any():
        raise ValueError(f"{path}: no person detected in any of the {frames} frames")
    track = repair_track(
        found.joints,
        found.present,
        blazepose_to_common14,
        FORMAT,
        str(path),
        max_gap=max_gap,
        bbox_scale=bbox_scale,
    )
    log.info(
        "%s: %d frames of MediaPipe pose keypoints (%d without a detection, %s fps, %d×%d)",
        path,
        len(track.frame_ids),
        int((~found.present).sum()),
        "no" if found.fps is None else f"{found.fps:g}",
        *found.image_size,
    )
    return track, found
