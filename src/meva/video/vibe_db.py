"""VIBE-format video databases (``{dataset}_{split}_db.pt``): safe loading, validation, sequences.

The community's preprocessed databases (VIBE, MEVA, TCMR) are **joblib** files despite the
``.pt`` suffix: a dict of per-frame arrays over all videos of a split, stored frame after frame —
``vid_name`` (N,), ``frame_id`` (N,), ``features`` (N, 2048), ``joints2D`` (N, J, 3) image pixels
and confidence, ``bbox`` (N, 4) ``(cx, cy, w, h)`` pixels, and for 3D datasets ``joints3D``
(N, 49 or 14, 3) metres, camera frame, ``pose`` (N, 72) with the camera-frame root, ``shape``
(N, 10), ``valid`` (N,). Sequences are the contiguous runs of equal ``vid_name``.

Loading never runs ``pickle.load``/``joblib.load`` on a user's file:
:func:`meva.video.joblib_reader.load_pickled` reads it with the restricted allow-list of
:mod:`meva.safe_pickle` and handles joblib's container itself.

Joints are converted to common-14 (LSP order) by name, following VIBE's tables: 3DPW stores
common-14 2D joints, MPI-INF-3DHP, H36M and PoseTrack the 49 SPIN joints, PennAction its 13 and
InstaVariety its 25 (OpenPose-style names, already in 224-pixel crop coordinates, no ``bbox``).
With ``openpose_fallback`` a common joint missing from the ground-truth part (confidence 0) is
taken from its OpenPose counterpart (e.g. ``rankle`` ← ``OP RAnkle``): OpenPose hips and neck sit
a few centimetres from the LSP ones, an approximation VIBE's 49-joint loss also makes. 3D joints:
SPIN indices 25–38 are the common 14.
"""

from __future__ import annotations

import logging
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from meva.geometry.joints import COMMON14_NAMES
from meva.plain_config import plain
from meva.video.camera import CROP_SIZE, normalize_to_crop
from meva.video.dataset import NUM_KEYPOINTS, VideoDatasetPart, VideoSequence
from meva.video.joblib_reader import load_pickled

__all__ = [
    "DATASET_FORMATS",
    "JOINT_NAMES",
    "VibeDatasetSpec",
    "VibeSplitEntry",
    "db_path",
    "db_sequences",
    "read_vibe_db",
    "sequence_runs",
    "split_entries",
    "to_common14",
    "vibe_split",
]

log = logging.getLogger(__name__)

# Joint names of the formats the databases use (VIBE's kp_utils tables; facts, not code).
_SPIN49 = (
    "OP Nose", "OP Neck", "OP RShoulder", "OP RElbow", "OP RWrist", "OP LShoulder", "OP LElbow",
    "OP LWrist", "OP MidHip", "OP RHip", "OP RKnee", "OP RAnkle", "OP LHip", "OP LKnee",
    "OP LAnkle", "OP REye", "OP LEye", "OP REar", "OP LEar", "OP LBigToe", "OP LSmallToe",
    "OP LHeel", "OP RBigToe", "OP RSmallToe", "OP RHeel", "rankle", "rknee", "rhip", "lhip",
    "lknee", "lankle", "rwrist", "relbow", "rshoulder", "lshoulder", "lelbow", "lwrist", "neck",
    "headtop", "hip", "thorax", "Spine (H36M)", "Jaw (H36M)", "Head (H36M)", "nose", "leye",
    "reye", "lear", "rear",
)  # fmt: skip
_PENNACTION13 = (
    "headtop", "lshoulder", "rshoulder", "lelbow", "relbow", "lwrist", "rwrist", "lhip", "rhip",
    "lknee", "rknee", "lankle", "rankle",
)  # fmt: skip
_INSTA25 = (
    "OP RHeel", "OP RKnee", "OP RHip", "OP LHip", "OP LKnee", "OP LHeel", "OP RWrist",
    "OP RElbow", "OP RShoulder", "OP LShoulder", "OP LElbow", "OP LWrist", "OP Neck", "headtop",
    "OP Nose", "OP LEye", "OP REye", "OP LEar", "OP REar", "OP LBigToe", "OP RBigToe",
    "OP LSmallToe", "OP RSmallToe", "OP LAnkle", "OP RAnkle",
)  # fmt: skip

JOINT_NAMES: Mapping[str, tuple[str, ...]] = {
    "spin": _SPIN49,
    "common": COMMON14_NAMES,
    "pennaction": _PENNACTION13,
    "insta": _INSTA25,
}

# The OpenPose joint standing in for each common-14 joint when the ground-truth one is missing.
_OPENPOSE_ALIAS = {
    "rankle": "OP RAnkle",
    "rknee": "OP RKnee",
    "rhip": "OP RHip",
    "lhip": "OP LHip",
    "lknee": "OP LKnee",
    "lankle": "OP LAnkle",
    "rwrist": "OP RWrist",
    "relbow": "OP RElbow",
    "rshoulder": "OP RShoulder",
    "lshoulder": "OP LShoulder",
    "lelbow": "OP LElbow",
    "lwrist": "OP LWrist",
    "neck": "OP Neck",
}


@dataclass(frozen=True)
class VibeDatasetSpec:
    """What a database of one dataset holds: its 2D joint format, whether its keypoints are
    already in 224-pixel crop coordinates (no ``bbox``), whether it has 3D labels, and its fps."""

    joints2d_format: str
    keypoints_in_crop: bool
    has_3d: bool
    fps: float


DATASET_FORMATS: Mapping[str, VibeDatasetSpec] = {
    "3dpw": VibeDatasetSpec("common", False, True, 30.0),
    "mpii3d": VibeDatasetSpec("spin", False, True, 25.0),
    "h36m": VibeDatasetSpec("spin", False, True, 25.0),
    "insta": VibeDatasetSpec("insta", True, False, 30.0),
    "pennaction": VibeDatasetSpec("pennaction", False, False, 30.0),
    "posetrack": VibeDatasetSpec("spin", False, False, 30.0),
}

# ----------------------------------------------------------------------------------------------
# Validation and conversion


def db_path(db_dir: str | Path, dataset: str, split: str) -> Path:
    """``{db_dir}/{dataset}_{split}_db.pt``, VIBE's naming."""
    return Path(db_dir) / f"{dataset}_{split}_db.pt"


def _spec(dataset: str) -> VibeDatasetSpec:
    if dataset not in DATASET_FORMATS:
        raise ValueError(f"dataset: expected one of {sorted(DATASET_FORMATS)}, got {dataset!r}")
    return DATASET_FORMATS[dataset]


def _check_key(
    db: Mapping[str, Any],
    key: str,
    path: Path,
    ndim: int,
    last: tuple[int, ...] | None,
    numeric: bool = True,
) -> np.ndarray:
    """``db[key]`` as an array of ``ndim`` dims, last dim in ``last``; else a clear error."""
    if key not in db:
        raise ValueError(f"{path}: missing key {key!r} (has {sorted(db)})")
    value = db[key]
    if not isinstance(value, np.ndarray):
        raise ValueError(f"{path}: key {key!r} must be a numpy array, got {type(value).__name__}")
    if value.ndim != ndim:
        raise ValueError(
            f"{path}: key {key!r} must have {ndim} dimensions, got shape {value.shape}"
        )
    if last is not None and value.shape[-1] not in last:
        raise ValueError(
            f"{path}: key {key!r} must have last dimension in {last}, got {value.shape}"
        )
    if numeric and not (np.issubdtype(value.dtype, np.number) or value.dtype == bool):
        raise ValueError(f"{path}: key {key!r} must be numeric, got dtype {value.dtype}")
    return value


def _check_finite(value: np.ndarray, key: str, path: Path) -> None:
    if not np.issubdtype(value.dtype, np.floating):
        return
    for start in range(0, value.shape[0], 65536):
        if not np.isfinite(value[start : start + 65536]).all():
            raise ValueError(f"{path}: key {key!r} contains NaN or infinite values")


def _names(value: np.ndarray, key: str, path: Path) -> np.ndarray:
    """``vid_name`` as a (N,) array of str (bytes decoded as UTF-8)."""
    if value.ndim != 1:
        raise ValueError(f"{path}: key {key!r} must have shape (N,), got {value.shape}")
    if value.dtype.kind == "U":
        return value
    if value.dtype.kind == "S":
        return np.char.decode(value, "utf-8")
    if value.dtype == object and all(isinstance(v, str | bytes) for v in value.tolist()):
        return np.asarray([v.decode() if isinstance(v, bytes) else v for v in value.tolist()])
    raise ValueError(f"{path}: key {key!r} must hold strings, got dtype {value.dtype}")


# Optional per-frame keys: (number of dimensions, allowed last dimension or None).
_OPTIONAL_KEYS = {
    "frame_id": (1, None),
    "pose": (2, (72,)),
    "shape": (2, (10,)),
    "valid": (1, None),
    "valid_i": (1, None),
    "has_smpl": (1, None),
}
# Above this median |coordinate| a joints3D array must be in millimetres, not metres.
_MAX_METRES = 20.0


def _check_joints(
    out: Mapping[str, np.ndarray], spec: VibeDatasetSpec, dataset: str, path: Path
) -> None:
    """Joint counts per format, and joints3D in metres."""
    expected = len(JOINT_NAMES[spec.joints2d_format])
    if out["joints2D"].shape[1] != expected:
        raise ValueError(
            f"{path}: key 'joints2D' must have {expected} joints for {dataset} "
            f"({spec.joints2d_format} format), got {out['joints2D'].shape}"
        )
    if not spec.has_3d:
        return
    joints3d = out["joints3D"]
    if joints3d.shape[1] not in (49, NUM_KEYPOINTS):
        raise ValueError(
            f"{path}: key 'joints3D' must have 49 (SPIN) or 14 (common) joints, "
            f"got {joints3d.shape}"
        )
    common = joints3d[:, 25:39, :3] if joints3d.shape[1] == 49 else joints3d[..., :3]
    if common.size and np.median(np.abs(common)) > _MAX_METRES:
        raise ValueError(f"{path}: key 'joints3D' looks like millimetres; expected metres")


def read_vibe_db(path: str | Path, dataset: str, mmap: bool = True) -> dict[str, np.ndarray]:
    """Load and validate one database; returns its arrays (``vid_name`` decoded to str).

    Checks that every required key is present (``vid_name``, ``features``, ``joints2D``,
    ``bbox`` unless the dataset's keypoints are in crop coordinates, ``joints3D`` for 3D datasets),
    shapes and dtypes, NaN, metres rather than millimetres, and that every per-frame array has
    as many rows as ``vid_name``; errors name the file and the key.
    """
    path = Path(path)
    spec = _spec(dataset)
    db = load_pickled(path, mmap=mmap)
    if not isinstance(db, dict):
        raise ValueError(f"{path}: expected a dict of arrays, got {type(db).__name__}")
    names = _check_key(db, "vid_name", path, 1, None, numeric=False)
    out: dict[str, np.ndarray] = {"vid_name": _names(names, "vid_name", path)}
    out["features"] = _check_key(db, "features", path, 2, None)
    out["joints2D"] = _check_key(db, "joints2D", path, 3, (3,))
    if not spec.keypoints_in_crop:
        out["bbox"] = _check_key(db, "bbox", path, 2, (4,))
    if spec.has_3d:
        out["joints3D"] = _check_key(db, "joints3D", path, 3, (3, 4))
    for key, (ndim, last) in _OPTIONAL_KEYS.items():
        if key in db:
            value = db[key]
            if isinstance(value, np.ndarray) and value.ndim == 2 and value.shape[1] == 1:
                value = value[:, 0]  # MPI-INF-3DHP stores valid_i as (N, 1)
            out[key] = _check_key({key: value}, key, path, ndim, last)
    n = out["vid_name"].shape[0]
    for key, value in out.items():
        if value.shape[0] != n:
            raise ValueError(
                f"{path}: key {key!r} has {value.shape[0]} rows but 'vid_name' has "
                f"{n}: every per-frame array must have one row per frame"
            )
    _check_joints(out, spec, dataset, path)
    for key in ("features", "joints2D", "bbox", "joints3D", "pose", "shape"):
        if key in out:
            _check_finite(out[key], key, path)
    return out


def to_common14(joints: np.ndarray, fmt: str, openpose_fallback: bool) -> np.ndarray:
    """Joints (N, J, C) in format ``fmt`` → common-14 (N, 14, C) by name; missing joints are 0."""
    if fmt not in JOINT_NAMES:
        raise ValueError(f"fmt: expected one of {sorted(JOINT_NAMES)}, got {fmt!r}")
    names = JOINT_NAMES[fmt]
    if joints.ndim != 3 or joints.shape[1] != len(names):
        raise ValueError(f"joints: expected (N, {len(names)}, C) for {fmt}, got {joints.shape}")
    out = np.zeros((joints.shape[0], NUM_KEYPOINTS, joints.shape[2]), dtype=np.float32)
    for k, name in enumerate(COMMON14_NAMES):
        if name in names:
            out[:, k] = joints[:, names.index(name)]
        alias = _OPENPOSE_ALIAS.get(name)
        if openpose_fallback and alias in names and joints.shape[2] == 3:
            missing = out[:, k, 2] <= 0
            out[missing, k] = joints[missing, names.index(alias)]
    return out


def _runs(names: np.ndarray, path: Path) -> list[tuple[str, int, int]]:
    """Contiguous runs ``(name, start, stop)`` of equal ``vid_name``; repeats get a suffix."""
    if names.shape[0] == 0:
        raise ValueError(f"{path}: the database has no frames")
    cuts = np.flatnonzero(names[1:] != names[:-1]) + 1
    starts = np.concatenate([[0], cuts])
    stops = np.concatenate([cuts, [names.shape[0]]])
    seen: dict[str, int] = {}
    runs = []
    for a, b in zip(starts.tolist(), stops.tolist(), strict=True):
        name = str(names[a])
        seen[name] = seen.get(name, 0) + 1
        if seen[name] > 1:
            log.warning(
                "%s: vid_name %r reappears after another video; kept as %r",
                path,
                name,
                f"{name}#{seen[name]}",
            )
            name = f"{name}#{seen[name]}"
        runs.append((name, a, b))
    return runs


def sequence_runs(names: np.ndarray, path: str | Path) -> list[tuple[str, int, int]]:
    """The sequences of a database: contiguous runs ``(name, start, stop)`` of equal
    ``vid_name`` (a name reappearing after another video gets a ``#2`` suffix, logged)."""
    return _runs(np.asarray(names), Path(path))


def _valid(db: Mapping[str, np.ndarray], valid_key: str | None, path: Path) -> np.ndarray:
    n = db["vid_name"].shape[0]
    if valid_key is None:
        return np.ones(n, dtype=bool)
    if valid_key not in db:
        raise ValueError(
            f"{path}: valid_key {valid_key!r} is not in the database (has {sorted(db)})"
        )
    return np.asarray(db[valid_key]).reshape(n) > 0


def db_sequences(
    db: Mapping[str, np.ndarray],
    path: str | Path,
    dataset: str,
    crop_scale: float,
    w_smpl: float,
    w_3d: float,
    openpose_fallback: bool,
    valid_key: str | None,
) -> list[VideoSequence]:
    """Cut a validated database (:func:`read_vibe_db`) into :class:`VideoSequence` objects.

    2D keypoints are crop-normalised with the database's ``bbox`` enlarged by ``crop_scale``
    (VIBE's 1.2) or, for crop-coordinate datasets, by ``2·x/224 − 1``. ``w_smpl`` is multiplied
    by the ``has_smpl`` flag where the database has one; ``valid_key`` names the evaluation mask
    (``None``: every frame is valid).
    """
    path = Path(path)
    spec = _spec(dataset)
    kp = to_common14(
        np.asarray(db["joints2D"], dtype=np.float32), spec.joints2d_format, openpose_fallback
    )
    if spec.keypoints_in_crop:
        kp[..., :2] = 2.0 * kp[..., :2] / CROP_SIZE - 1.0
    else:
        bbox = np.asarray(db["bbox"], dtype=np.float32)
        kp[..., :2] = normalize_to_crop(kp[..., :2], bbox, scale=crop_scale)
    joints3d = None
    if spec.has_3d:
        j3d = np.asarray(db["joints3D"], dtype=np.float32)[..., :3]
        joints3d = j3d[:, 25:39] if j3d.shape[1] == 49 else j3d
    has_smpl = "pose" in db and "shape" in db
    smpl_weight = np.full(kp.shape[0], w_smpl if has_smpl else 0.0, dtype=np.float32)
    if has_smpl and "has_smpl" in db:
        smpl_weight *= np.asarray(db["has_smpl"], dtype=np.float32)
    valid = _valid(db, valid_key, path)
    sequences = []
    for name, a, b in _runs(db["vid_name"], path):
        sequences.append(
            VideoSequence(
                name=name,
                dataset=dataset,
                fps=spec.fps,
                features=db["features"][a:b],
                kp2d=kp[a:b],
                w_smpl=smpl_weight[a:b],
                w_3d=np.full(b - a, w_3d if joints3d is not None else 0.0, dtype=np.float32),
                valid=valid[a:b],
                joints3d=None if joints3d is None else joints3d[a:b],
                pose=np.asarray(db["pose"][a:b], dtype=np.float32) if has_smpl else None,
                betas=np.asarray(db["shape"][a:b], dtype=np.float32) if has_smpl else None,
                bbox=None if "bbox" not in db else np.asarray(db["bbox"][a:b], dtype=np.float32),
                frame_id=None if "frame_id" not in db else np.asarray(db["frame_id"][a:b]),
            )
        )
    return sequences


@dataclass(frozen=True)
class VibeSplitEntry:
    """One database of a split in ``conf/video/vibe_db.yaml``: the file's own split name
    (``db_split``; the released MEVA validates on ``mpii3d_test_db.pt``), the training
    ``stride``, loss weights and the evaluation mask key (``None``: all frames)."""

    db_split: str
    stride: int
    w_smpl: float
    w_3d: float
    valid_key: str | None


def split_entries(cfg: Mapping[str, Any], split: str) -> dict[str, Mapping[str, Any]]:
    """The database entries of ``split``: ``splits.<split>``, except that with
    ``select_on_test: true`` the validation split is ``val_on_test`` (the originals' checkpoint
    selection on MPI-INF-3DHP's test database). Without the switch a validation entry on a
    ``test`` database is refused."""
    select_on_test = cfg.get("select_on_test", False)
    if not isinstance(select_on_test, bool):
        raise TypeError(f"video.select_on_test: expected true or false, got {select_on_test!r}")
    if split == "val" and select_on_test:
        log.warning("Selecting the checkpoint on test data <video.select_on_test=true>: %s",
                    sorted(cfg["val_on_test"]))  # fmt: skip
        return dict(cfg["val_on_test"])
    entries = dict(cfg["splits"][split])
    if split == "val":
        on_test = sorted(d for d, e in entries.items() if e.get("db_split") == "test")
        if on_test:
            raise ValueError(
                f"video.splits.val.{on_test[0]}.db_split=test: the checkpoint would be selected "
                "on a test database; validate on a non-test one (the default: 3dpw val), or set "
                "video.select_on_test=true to select on test knowingly (its rows are flagged "
                "'selected on test')"
            )
    return entries


def vibe_split(video_cfg: Mapping[str, Any], split: str) -> dict[str, VideoDatasetPart]:
    """The databases of ``split`` as :class:`~meva.video.dataset.VideoDatasetPart` objects."""
    cfg = dict(plain(video_cfg))
    splits = cfg["splits"]
    if split not in splits:
        raise ValueError(f"split: expected one of {sorted(splits)}, got {split!r}")
    parts = {}
    for dataset, entry in split_entries(cfg, split).items():
        spec = VibeSplitEntry(**entry)
        path = db_path(cfg["db_dir"], dataset, spec.db_split)
        log.info("Reading %s <video.splits.%s.%s>", path, split, dataset)
        db = read_vibe_db(path, dataset, mmap=cfg["mmap"])
        sequences = db_sequences(
            db,
            path,
            dataset,
            crop_scale=cfg["crop_scale"],
            w_smpl=spec.w_smpl,
            w_3d=spec.w_3d,
            openpose_fallback=cfg["openpose_fallback"],
            valid_key=spec.valid_key,
        )
        parts[dataset] = VideoDatasetPart(name=dataset, sequences=sequences, stride=spec.stride)
    return parts
