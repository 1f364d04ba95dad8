"""AMASS ``.npz`` motion files → SMPL-24 clips at 30 fps; a folder of them is a corpus.

An AMASS file holds ``poses`` (T, 156) SMPL-H axis-angle (52 joints: body 0–21, left hand
22–36, right hand 37–51), ``trans`` (T, 3) metres, ``betas`` (16,), ``mocap_framerate`` (also
spelled ``mocap_frame_rate``) and ``gender``. SMPL-24 takes body joints 0–21, SMPL joint 22 ←
SMPL-H 22 (left index1) and 23 ← SMPL-H 37 (right index1), as VIBE's preprocessing does; files
with (T, 72) SMPL poses are taken as they are. ``betas`` keeps the first 10.

AMASS's world is Z-up; meva's is Y-up (:mod:`meva.motion.clip`). With ``z_up=True`` (the
default) the world is turned by Rx(−90°) (z → y, y → −z): the root orientation is
pre-multiplied and the pelvis position rotated. SMPL's ``trans`` is not the pelvis position but
its offset from the rest pelvis ``J0``, which depends on the body's shape; the rotation uses
``pelvis_rest`` (default: the built-in body's, at the origin), which is exact for a body whose
rest pelvis is at the origin and off by ``(R − I)·J0`` otherwise.

Files are read with ``allow_pickle=False``. AMASS folders also hold one ``shape.npz`` per
subject (betas and gender only); :func:`load_amass_folder` leaves those out and logs it.
"""

from __future__ import annotations

import logging
import os
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation
from tqdm import tqdm

from meva.motion.clip import CANONICAL_FPS, NUM_JOINTS, MotionClip
from meva.motion.resample import resample_clip

log = logging.getLogger(__name__)

__all__ = ["SHAPE_FILE_NAME", "Z_UP_TO_Y_UP", "load_amass", "load_amass_folder", "smplh_to_smpl24"]

SHAPE_FILE_NAME = "shape.npz"
# Rx(−90°): maps AMASS's +Z (up) to meva's +Y and AMASS's +Y to −Z.
Z_UP_TO_Y_UP = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, -1.0, 0.0]])
_SMPLH_JOINTS = 52
_SMPLH_LEFT_INDEX1, _SMPLH_RIGHT_INDEX1 = 22, 37
_FRAMERATE_KEYS = ("mocap_framerate", "mocap_frame_rate")


def smplh_to_smpl24(poses: np.ndarray) -> np.ndarray:
    """SMPL-H axis-angle (T, 156) → SMPL-24 (T, 24, 3): body 0–21, index1 of each hand."""
    poses = np.asarray(poses)
    if poses.ndim != 2 or poses.shape[1] != 3 * _SMPLH_JOINTS:
        raise ValueError(f"poses: expected SMPL-H shape (T, 156), got {poses.shape}")
    joints = poses.reshape(len(poses), _SMPLH_JOINTS, 3)
    keep = [*range(22), _SMPLH_LEFT_INDEX1, _SMPLH_RIGHT_INDEX1]
    return joints[:, keep]


def _read_arrays(path: Path) -> dict[str, np.ndarray]:
    try:
        with np.load(path, allow_pickle=False) as data:
            return {k: data[k] for k in data.files}
    except ValueError as err:
        raise ValueError(f"{path}: not a plain-array npz ({err})") from None
    except (OSError, EOFError) as err:
        raise ValueError(f"{path}: cannot read the npz ({err})") from None


def _pose_array(arrays: dict[str, np.ndarray], path: Path) -> np.ndarray:
    if "poses" not in arrays:
        raise ValueError(
            f"{path}: missing 'poses' (the file has {sorted(arrays)}); an AMASS "
            "motion file needs poses (T, 156), trans (T, 3) and mocap_framerate"
        )
    poses = np.asarray(arrays["poses"], dtype=np.float64)
    if poses.ndim == 2 and poses.shape[1] == 3 * NUM_JOINTS:
        return poses.reshape(len(poses), NUM_JOINTS, 3)
    if poses.ndim == 2 and poses.shape[1] == 3 * _SMPLH_JOINTS:
        return smplh_to_smpl24(poses)
    raise ValueError(f"{path}: 'poses' must be SMPL-H (T, 156) or SMPL (T, 72), got {poses.shape}")


def _frame_rate(arrays: dict[str, np.ndarray], path: Path) -> float:
    for key in _FRAMERATE_KEYS:
        if key in arrays:
            fps = float(np.asarray(arrays[key]).reshape(()))
            if not fps > 0:
                raise ValueError(f"{path}: {key} must be positive, got {fps}")
            return fps
    raise ValueError(
        f"{path}: missing the frame rate ('mocap_framerate'); the file has {sorted(arrays)}"
    )


def load_amass(
    path: str | os.PathLike,
    target_fps: float | None = CANONICAL_FPS,
    z_up: bool = True,
    pelvis_rest: np.ndarray | None = None,
    subject: str | None = None,
) -> MotionClip:
    """Read one AMASS motion file as a SMPL-24 clip (see the module docstring).

    Args:
        target_fps: output frame rate (None keeps ``mocap_framerate``).
        z_up: the file's world is Z-up (AMASS); turn it to meva's Y-up.
        pelvis_rest: (3,) rest pelvis joint of the body the clip will drive (default origin).
        subject: performer id (default: the file's folder name).
    """
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"AMASS file not found: {path}")
    arrays = _read_arrays(path)
    poses = _pose_array(arrays, path)
    if "trans" not in arrays:
        raise ValueError(f"{path}: missing 'trans' (T, 3); the file has {sorted(arrays)}")
    trans = np.asarray(arrays["trans"], dtype=np.float64)
    if trans.shape != (poses.shape[0], 3):
        raise ValueError(
            f"{path}: 'trans' must have shape ({poses.shape[0]}, 3), got {trans.shape}"
        )
    if poses.shape[0] == 0:
        raise ValueError(f"{path}: the motion has no frames")
    if not (np.isfinite(poses).all() and np.isfinite(trans).all()):
        raise ValueError(f"{path}: poses or trans contain NaN or infinite values")
    fps = _frame_rate(arrays, path)
    betas = None
    if "betas" in arrays:
        betas = np.asarray(arrays["betas"], dtype=np.float64).reshape(-1)[:10]
        if betas.shape != (10,) or not np.isfinite(betas).all():
            raise ValueError(f"{path}: 'betas' must hold at least 10 finite values")
    if z_up:
        poses, trans = _z_up_to_y_up(poses, trans, pelvis_rest)
    clip = MotionClip(
        poses=poses,
        trans=trans,
        fps=fps,
        source="amass",
        subject=path.parent.name if subject is None else str(subject),
        name=path.stem,
        betas=betas,
    )
    return clip if target_fps is None else resample_clip(clip, target_fps)


def _z_up_to_y_up(
    poses: np.ndarray, trans: np.ndarray, pelvis_rest: np.ndarray | None
) -> tuple[np.ndarray, np.ndarray]:
    """Turn the world by :data:`Z_UP_TO_Y_UP`: root orientation and pelvis position."""
    j0 = np.zeros(3) if pelvis_rest is None else np.asarray(pelvis_rest, dtype=np.float64)
    root = Rotation.from_matrix(Z_UP_TO_Y_UP) * Rotation.from_rotvec(poses[:, 0])
    poses = poses.copy()
    poses[:, 0] = root.as_rotvec()
    pelvis = (trans + j0) @ Z_UP_TO_Y_UP.T
    return poses, pelvis - j0


def load_amass_folder(
    root: str | os.PathLike,
    target_fps: float | None = CANONICAL_FPS,
    z_up: bool = True,
    pelvis_rest: np.ndarray | None = None,
) -> list[MotionClip]:
    """Every motion ``.npz`` under ``root`` (recursively, sorted), as clips.

    The subject of a clip is its folder relative to ``root`` (AMASS: ``<dataset>/<subject>``).
    """
    root = Path(root)
    if not root.is_dir():
        raise FileNotFoundError(f"AMASS folder not found: {root}")
    files = sorted(root.rglob("*.npz"))
    shapes = [f for f in files if f.name == SHAPE_FILE_NAME]
    if shapes:
        log.info(
            "%s: leaving out %d per-subject %s files (betas only, no motion)",
            root,
            len(shapes),
            SHAPE_FILE_NAME,
        )
    motions = [f for f in files if f.name != SHAPE_FILE_NAME]
    if not motions:
        raise FileNotFoundError(f"{root}: no AMASS motion .npz files found")
    clips = []
    for f in tqdm(motions, desc=f"AMASS {root.name}", unit="file", disable=len(motions) < 20):
        folder = f.parent.relative_to(root).as_posix()
        subject = root.name if folder == "." else folder
        clips.append(load_amass(f, target_fps, z_up, pelvis_rest, subject=subject))
    return clips
