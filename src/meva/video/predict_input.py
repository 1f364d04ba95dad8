"""Inputs of ``stage=predict``: a sequence a user brings, without labels, told apart by its path.

- a **features file** (``.npz``): ``features`` (T, D) float; optional ``bboxes`` (T, 4)
  ``(cx, cy, w, h)`` pixels (the square crops the features were computed on), ``fps``
  (scalar), ``frame_ids`` (T,), ``image_size`` (2,) ``(W, H)`` pixels and
  ``keypoints`` (T, 14, 3) common-14 pixels + confidence (shown in the preview);
- a **VIBE-format database without labels** (``.pt`` / ``.pkl`` / ``.joblib``, read safely by
  :func:`meva.video.joblib_reader.load_pickled`): ``vid_name``, ``features``; optional
  ``bbox`` (enlarged by ``bbox_scale``, VIBE's crop), ``frame_id``, ``joints2D`` (14 common,
  49 SPIN, 25 InstaVariety or 13 PennAction joints, pixels); one :class:`PredictInput` per video;
- a **folder of OpenPose JSON files** (:func:`meva.video.openpose.read_openpose_folder`): 2D
  keypoints only, for a model trained on keypoints;
- a **video file**, recognised by its first bytes (MP4/MOV ``ftyp``, AVI ``RIFF``, Matroska /
  WebM), goes through the offline 2D detector (:func:`meva.video.video_detector.read_video_track`,
  the optional extra ``pip install -e '.[video]'``; refused with that hint without it): 2D
  keypoints, the frame rate of the container and the image size; a file that is named like a
  video but is not one is refused as such.

:func:`resample` brings an input to the model's frame rate (linear interpolation of features,
boxes and keypoints over time); :func:`sample_frames` samples any per-frame array at fractional
frame positions (the way back to the input's frames).
"""

from __future__ import annotations

import dataclasses
import logging
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from meva.motion.resample import resample_times
from meva.video.camera import normalize_to_crop
from meva.video.joblib_reader import load_pickled
from meva.video.keypoint_track import KeypointTrack
from meva.video.openpose import read_openpose_folder
from meva.video.vibe_db import JOINT_NAMES, sequence_runs, to_common14
from meva.video.video_detector import read_video_track

__all__ = [
    "VIDEO_SUFFIXES",
    "PredictInput",
    "check_input_path",
    "read_predict_input",
    "resample",
    "sample_frames",
]

log = logging.getLogger(__name__)

VIDEO_SUFFIXES = (".mp4", ".mov", ".m4v", ".avi", ".mkv", ".webm")
_DB_SUFFIXES = (".pt", ".pkl", ".joblib")
_DB_FORMATS = {len(names): fmt for fmt, names in JOINT_NAMES.items()}


@dataclass(frozen=True)
class PredictInput:
    """One person's sequence to predict on.

    ``features`` (T, D) float32 or None (keypoint input); ``keypoints`` (T, 14, 3) common-14
    image pixels + confidence, or None; ``bboxes`` (T, 4) ``(cx, cy, w, h)`` pixels or None;
    ``frame_ids`` (T,) int64; ``fps`` frames per second; ``fps_given`` whether the input stated
    it; ``filled`` (T,) True on frames made up by a repair; ``image_size`` ``(W, H)`` or None.
    """

    name: str
    source: str
    features: np.ndarray | None
    keypoints: np.ndarray | None
    bboxes: np.ndarray | None
    frame_ids: np.ndarray
    fps: float
    fps_given: bool
    filled: np.ndarray
    image_size: tuple[int, int] | None = None

    @property
    def num_frames(self) -> int:
        return int(self.frame_ids.shape[0])

    def crop_keypoints(self) -> np.ndarray | None:
        """Common-14 keypoints (T, 14, 3) crop-normalised to the boxes ([−1, 1]) + confidence."""
        if self.keypoints is None or self.bboxes is None:
            return None
        xy = normalize_to_crop(self.keypoints[..., :2], self.bboxes)
        return np.concatenate([xy, self.keypoints[..., 2:]], axis=-1).astype(np.float32)


def sample_frames(values: np.ndarray, positions: np.ndarray) -> np.ndarray:
    """``values`` (T, ...) linearly interpolated over axis 0 at fractional frame ``positions``
    (N,) in [0, T − 1]."""
    positions = np.clip(np.asarray(positions, dtype=np.float64), 0, len(values) - 1)
    lo = np.floor(positions).astype(np.int64)
    hi = np.minimum(lo + 1, len(values) - 1)
    w = (positions - lo).reshape(-1, *([1] * (values.ndim - 1)))
    out = values[lo] * (1 - w) + values[hi] * w
    return out.astype(values.dtype, copy=False)


def resample(inp: PredictInput, target_fps: float) -> tuple[PredictInput, np.ndarray]:
    """``inp`` at ``target_fps`` and the fractional input-frame position (N,) of each new frame;
    the same object and ``arange(T)`` when the rates agree."""
    if abs(inp.fps - target_fps) < 1e-6 * target_fps:
        return inp, np.arange(inp.num_frames, dtype=np.float64)
    positions = resample_times(inp.num_frames, inp.fps, target_fps)

    def at(x: np.ndarray | None) -> np.ndarray | None:
        return None if x is None else sample_frames(x, positions)

    keypoints = at(inp.keypoints)
    if keypoints is not None:  # a joint counts as seen only where both neighbours saw it
        lo = np.floor(positions).astype(np.int64)
        hi = np.minimum(lo + 1, inp.num_frames - 1)
        conf = np.minimum(inp.keypoints[lo, :, 2], inp.keypoints[hi, :, 2])
        keypoints[..., 2] = conf
    filled = (
        inp.filled[np.floor(positions).astype(np.int64)]
        | inp.filled[np.ceil(positions).astype(np.int64)]
    )
    frame_ids = sample_frames(inp.frame_ids.astype(np.float64), positions)
    out = dataclasses.replace(
        inp,
        features=at(inp.features),
        keypoints=keypoints,
        bboxes=at(inp.bboxes),
        frame_ids=frame_ids,
        fps=float(target_fps),
        filled=filled,
    )
    log.info(
        "%s: resampled from %g to %g fps (%d → %d frames, linear interpolation); the outputs "
        "are sampled back at the input's %d frames",
        inp.name,
        inp.fps,
        target_fps,
        inp.num_frames,
        len(positions),
        inp.num_frames,
    )
    return out, positions


def _array(data: dict, key: str, path: Path, ndim: int, last: tuple[int, ...] | None) -> np.ndarray:
    value = np.asarray(data[key])
    if value.ndim != ndim or (last is not None and value.shape[1:] != last):
        want = f"({', '.join(['T', *map(str, last)])})" if last is not None else f"{ndim}-d"
        raise ValueError(f"{path}: key {key!r} must be {want}, got shape {value.shape}")
    if value.dtype.kind in "fc" and not np.isfinite(value).all():
        raise ValueError(f"{path}: key {key!r} contains NaN or infinite values")
    return value


def _fps(value: object, path: Path, fps: float | None) -> tuple[float, bool]:
    """The frame rate: ``predict.fps`` wins over the file's; (30, False) when neither says."""
    if fps is not None:
        return float(fps), True
    if value is None:
        return 30.0, False
    rate = float(np.asarray(value).reshape(()))
    if not rate > 0:
        raise ValueError(f"{path}: key 'fps' must be positive, got {rate}")
    return rate, True


def _read_features(path: Path, fps: float | None) -> list[PredictInput]:
    try:
        data = dict(np.load(path, allow_pickle=False))
    except (ValueError, OSError) as err:
        raise ValueError(f"{path}: not a readable npz features file ({err})") from None
    if "features" not in data:
        raise ValueError(f"{path}: no 'features' array (T, D); the file has {sorted(data)}")
    features = _array(data, "features", path, 2, None).astype(np.float32)
    num = features.shape[0]
    if num == 0:
        raise ValueError(f"{path}: 'features' has no frames")
    bboxes = _array(data, "bboxes", path, 2, (4,)) if "bboxes" in data else None
    keypoints = _array(data, "keypoints", path, 3, (14, 3)) if "keypoints" in data else None
    frame_ids = _array(data, "frame_ids", path, 1, None) if "frame_ids" in data else np.arange(num)
    for key, value in (("bboxes", bboxes), ("keypoints", keypoints), ("frame_ids", frame_ids)):
        if value is not None and value.shape[0] != num:
            raise ValueError(f"{path}: key {key!r} has {value.shape[0]} rows, 'features' {num}")
    size = None
    if "image_size" in data:
        size = tuple(int(v) for v in np.asarray(data["image_size"]).reshape(-1))
        if len(size) != 2 or min(size) <= 0:
            raise ValueError(f"{path}: key 'image_size' must be (W, H) pixels, got {size}")
    rate, given = _fps(data.get("fps"), path, fps)
    return [
        PredictInput(
            name=path.stem,
            source=str(path),
            features=features,
            keypoints=keypoints,
            bboxes=bboxes,
            frame_ids=frame_ids.astype(np.int64),
            fps=rate,
            fps_given=given,
            filled=np.zeros(num, dtype=bool),
            image_size=size,  # type: ignore[arg-type]
        )
    ]


def _read_db(path: Path, fps: float | None, bbox_scale: float) -> list[PredictInput]:
    db = load_pickled(path)
    if not isinstance(db, dict) or "features" not in db or "vid_name" not in db:
        keys = sorted(db) if isinstance(db, dict) else type(db).__name__
        raise ValueError(
            f"{path}: not a VIBE-format database (needs 'vid_name' and 'features'; got {keys})"
        )
    features = _array(db, "features", path, 2, None).astype(np.float32)
    num = features.shape[0]
    names = np.asarray(db["vid_name"])
    names = np.array([n.decode() if isinstance(n, bytes) else str(n) for n in names])
    bbox = _array(db, "bbox", path, 2, (4,)) if "bbox" in db else None
    frame_id = np.asarray(db["frame_id"]).reshape(-1) if "frame_id" in db else np.arange(num)
    keypoints = None
    if "joints2D" in db:
        joints = _array(db, "joints2D", path, 3, None)
        fmt = _DB_FORMATS.get(joints.shape[1])
        if fmt is None or joints.shape[2] != 3:
            raise ValueError(
                f"{path}: key 'joints2D' must be (N, J, 3) with J in "
                f"{sorted(_DB_FORMATS)}, got {joints.shape}"
            )
        keypoints = to_common14(joints.astype(np.float32), fmt, openpose_fallback=True)
    for key, value in (
        ("vid_name", names),
        ("bbox", bbox),
        ("frame_id", frame_id),
        ("joints2D", keypoints),
    ):
        if value is not None and value.shape[0] != num:
            raise ValueError(f"{path}: key {key!r} has {value.shape[0]} rows, 'features' {num}")
    rate, given = _fps(db.get("fps"), path, fps)
    out = []
    for name, a, b in sequence_runs(names, path):
        out.append(
            PredictInput(
                name=name.replace("/", "_"),
                source=f"{path}:{name}",
                features=features[a:b],
                keypoints=None if keypoints is None else keypoints[a:b],
                bboxes=None if bbox is None else _crop_boxes(bbox[a:b], bbox_scale),
                frame_ids=frame_id[a:b].astype(np.int64),
                fps=rate,
                fps_given=given,
                filled=np.zeros(b - a, dtype=bool),
            )
        )
    return out


def _crop_boxes(bbox: np.ndarray, scale: float) -> np.ndarray:
    """A database's ``bbox`` rows → VIBE's square crops (side ``max(w, h)·scale``)."""
    side = np.maximum(bbox[:, 2], bbox[:, 3]) * scale
    return np.stack([bbox[:, 0], bbox[:, 1], side, side], axis=1).astype(np.float64)


def _video_kind(path: Path) -> str | None:
    """The container named by the file's first bytes, or None when it is not a video."""
    head = path.read_bytes()[:16] if path.stat().st_size else b""
    if head[4:8] == b"ftyp":
        return "MP4/MOV"
    if head[:4] == b"RIFF" and head[8:12] == b"AVI ":
        return "AVI"
    if head[:4] == b"\x1a\x45\xdf\xa3":
        return "Matroska/WebM"
    return None


def check_input_path(path: str | Path) -> Path:
    """``path`` if it is a file or a non-empty folder; else the error ``stage=predict`` gives."""
    path = Path(path)
    if not path.exists():
        raise FileNotFoundError(f"predict.input={path}: no such file or folder")
    if path.is_dir() and not any(path.iterdir()):
        raise ValueError(
            f"predict.input={path}: the folder is empty; expected OpenPose *.json files (one per "
            "frame)"
        )
    return path


def read_predict_input(
    path: str | Path,
    fps: float | None = None,
    keypoint_format: str = "auto",
    max_gap: int = 10,
    bbox_scale: float = 1.2,
) -> list[PredictInput]:
    """The sequences at ``path`` (see the module docstring); ``fps`` overrides the input's own
    frame rate. Errors name the path and what was expected."""
    path = check_input_path(path)
    if path.is_dir():
        track = read_openpose_folder(path, keypoint_format, max_gap, bbox_scale)
        return [_keypoint_input(path.name, path, track, _fps(None, path, fps))]
    suffix = path.suffix.lower()
    if suffix == ".npz":
        return _read_features(path, fps)
    if suffix in _DB_SUFFIXES:
        return _read_db(path, fps, bbox_scale)
    kind = _video_kind(path)
    if kind is None:
        what = (
            "named like a video but is not one" if suffix in VIDEO_SUFFIXES else "not a known input"
        )
        raise ValueError(
            f"predict.input={path}: {what} (its first bytes are no MP4/MOV, AVI or Matroska "
            "header); expected a features .npz, a VIBE-format database (.pt/.pkl/.joblib), a "
            "folder of OpenPose JSON files or a video file"
        )
    return [_read_video(path, kind, fps, max_gap, bbox_scale)]


def _read_video(
    path: Path, kind: str, fps: float | None, max_gap: int, bbox_scale: float
) -> PredictInput:
    """A video file through the 2D detector: keypoints, the container's frame rate (``fps``
    overrides it) and the image size."""
    log.info("%s: a %s video; running the MediaPipe pose detector on its frames", path, kind)
    track, found = read_video_track(
        path, max_gap=max_gap, bbox_scale=bbox_scale, where=f"predict.input={path}"
    )
    return _keypoint_input(
        path.stem, path, track, _fps(found.fps, path, fps), image_size=found.image_size
    )


def _keypoint_input(
    name: str,
    path: Path,
    track: KeypointTrack,
    rate: tuple[float, bool],
    image_size: tuple[int, int] | None = None,
) -> PredictInput:
    """A keypoints-only input from a repaired track (OpenPose folder or detected video);
    ``rate`` is (fps, whether it was given rather than assumed)."""
    return PredictInput(
        name=name,
        source=str(path),
        features=None,
        keypoints=track.keypoints,
        bboxes=track.bboxes,
        frame_ids=track.frame_ids,
        fps=rate[0],
        fps_given=rate[1],
        filled=track.filled,
        image_size=image_size,
    )
