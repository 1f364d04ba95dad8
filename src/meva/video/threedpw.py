"""3DPW sequence pickles (``sequenceFiles/{train,validation,test}/*.pkl``) as per-person clips.

Each file is a Python 2 pickle (read with latin-1 through the restricted unpickler of
:func:`meva.video.joblib_reader.load_pickled`: numpy arrays and builtins only) holding, per person
``p``: ``poses[p]`` (N, 72) SMPL axis-angle and ``trans[p]`` (N, 3) in 3DPW's world frame,
``betas[p]`` (≥ 10,), ``campose_valid[p]`` (N,) and ``poses2d[p]`` (N, 3, 18) OpenPose-style
keypoints; shared by all people: ``cam_poses`` (N, 4, 4) world→camera extrinsics (OpenCV camera,
+Y down), ``cam_intrinsics`` (3, 3), ``img_frame_ids`` (N,), ``sequence``, ``genders``. Frames are
at 30 fps.

:func:`read_3dpw_sequence` returns one :class:`ThreeDPWPerson` per person whose clip has the
**camera-frame** root orientation (as VIBE builds its 3DPW ground truth and MEVA evaluates its
VAE, Table 1) and translation, with ``valid`` = ``campose_valid``. The camera-frame translation
needs the rest pelvis of the person's shape; it comes from the given body model (the built-in
body's pelvis differs from SMPL's by a few centimetres, so pass the SMPL model when translation
matters). Frames whose camera pose is invalid keep ``valid`` False; if their extrinsics are not a
rotation, the nearest valid frame's camera is used so the clip stays finite.

:func:`threedpw_split` is ``video=threedpw`` (``conf/video/threedpw.yaml``): the persons of a
split as :class:`~meva.video.dataset.VideoSequence` objects, with the features a frame-wise
backbone saved for them (3DPW ships no features).
"""

from __future__ import annotations

import logging
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch

from meva.geometry.body import BodyModel
from meva.geometry.joints import COMMON14_NAMES
from meva.motion.clip import MotionClip
from meva.plain_config import plain
from meva.video.camera import bbox_from_keypoints, normalize_to_crop, smpl_to_camera
from meva.video.dataset import VideoDatasetPart, VideoSequence
from meva.video.joblib_reader import load_pickled

__all__ = [
    "OPENPOSE18_NAMES",
    "THREEDPW_FPS",
    "ThreeDPWPerson",
    "read_3dpw_sequence",
    "read_3dpw_split",
    "threedpw_split",
]

log = logging.getLogger(__name__)

THREEDPW_FPS = 30.0
_SPLIT_FOLDERS = {"train": "train", "val": "validation", "validation": "validation", "test": "test"}
_REQUIRED = ("poses", "trans", "betas", "cam_poses", "campose_valid")


@dataclass(frozen=True)
class ThreeDPWPerson:
    """One person of one 3DPW sequence.

    ``clip``: SMPL poses/trans in the camera frame (``frame="camera"``) or 3DPW's world frame,
    30 fps, ``betas`` (10,), ``source="3dpw"``, ``name = subject = "<sequence>_<person>"``;
    ``valid`` (T,) ``campose_valid``; ``frame_ids`` (T,) image indices; ``cam_poses`` (T, 4, 4);
    ``intrinsics`` (3, 3) or None; ``keypoints2d`` (T, 18, 3) pixels and confidence, or None;
    ``gender`` (``"m"``/``"f"``/``""``).
    """

    clip: MotionClip
    valid: np.ndarray
    frame_ids: np.ndarray
    cam_poses: np.ndarray
    intrinsics: np.ndarray | None
    keypoints2d: np.ndarray | None
    gender: str


def _array(value: Any, path: Path, key: str, shape: tuple[int, ...]) -> np.ndarray:
    """``value`` as a float64 array of ``shape`` (−1 = any), else an error naming file and key."""
    try:
        array = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError) as err:
        raise ValueError(f"{path}: key {key!r} is not a numeric array ({err})") from err
    if array.ndim != len(shape) or any(
        s not in (-1, n) for s, n in zip(shape, array.shape, strict=True)
    ):
        want = "(" + ", ".join("N" if s == -1 else str(s) for s in shape) + ")"
        raise ValueError(f"{path}: key {key!r} must have shape {want}, got {array.shape}")
    return array


def _per_person(data: dict, key: str, path: Path, count: int) -> list:
    value = data[key]
    if not isinstance(value, list | tuple) or len(value) != count:
        got = len(value) if isinstance(value, list | tuple) else type(value).__name__
        raise ValueError(
            f"{path}: key {key!r} must be a list with one entry per person ({count}), got {got}"
        )
    return list(value)


def _repair_cameras(cam: np.ndarray, valid: np.ndarray, path: Path) -> np.ndarray:
    """Replace non-rotation extrinsics of invalid frames by the nearest valid frame's."""
    R = cam[:, :3, :3]
    is_rotation = np.isfinite(cam).all(axis=(1, 2)) & (
        np.abs(np.einsum("tij,tkj->tik", R, R) - np.eye(3)).max(axis=(1, 2)) < 1e-3
    )
    if not is_rotation[valid].all():
        frame = int(np.flatnonzero(valid & ~is_rotation)[0])
        raise ValueError(
            f"{path}: key 'cam_poses' frame {frame} is marked valid but its "
            "rotation is not orthonormal"
        )
    if is_rotation.all():
        return cam
    good = np.flatnonzero(is_rotation)
    if good.size == 0:
        raise ValueError(f"{path}: key 'cam_poses' has no frame with a proper rotation")
    nearest = good[np.abs(np.arange(cam.shape[0])[:, None] - good[None]).argmin(axis=1)]
    return cam[nearest]


def _load_sequence(path: Path) -> tuple[dict, int, np.ndarray, np.ndarray, np.ndarray | None]:
    """The checked pickle: (data, number of people, cam_poses (N, 4, 4), frame ids (N,),
    intrinsics (3, 3) or None)."""
    data = load_pickled(path)
    if not isinstance(data, dict):
        raise ValueError(f"{path}: expected a dict, got {type(data).__name__}")
    missing = [k for k in _REQUIRED if k not in data]
    if missing:
        raise ValueError(f"{path}: missing key(s) {missing} (has {sorted(data)})")
    people = len(data["poses"]) if isinstance(data["poses"], list | tuple) else -1
    if people < 1:
        raise ValueError(f"{path}: key 'poses' must be a non-empty list of (N, 72) arrays")
    cam_poses = _array(data["cam_poses"], path, "cam_poses", (-1, 4, 4))
    N = cam_poses.shape[0]
    frame_ids = np.asarray(data.get("img_frame_ids", np.arange(N))).astype(np.int64).reshape(-1)
    if frame_ids.shape != (N,):
        raise ValueError(
            f"{path}: key 'img_frame_ids' must have {N} entries, got {frame_ids.shape}"
        )
    intrinsics = (
        _array(data["cam_intrinsics"], path, "cam_intrinsics", (3, 3))
        if "cam_intrinsics" in data
        else None
    )
    return data, people, cam_poses, frame_ids, intrinsics


def _person_arrays(
    per: Mapping[str, list], p: int, path: Path, N: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Person ``p``'s checked (poses (N, 72), trans (N, 3), campose_valid (N,), betas (10,))."""
    where = f"key {{!r}}[{p}]"
    poses = _array(per["poses"][p], path, where.format("poses"), (N, 72))
    trans = _array(per["trans"][p], path, where.format("trans"), (N, 3))
    valid = np.asarray(per["campose_valid"][p]).reshape(-1).astype(bool)
    if valid.shape != (N,):
        raise ValueError(
            f"{path}: {where.format('campose_valid')} must have {N} entries, got {valid.shape}"
        )
    betas_all = _array(per["betas"][p], path, where.format("betas"), (-1,))
    if betas_all.shape[0] < 10:
        raise ValueError(
            f"{path}: {where.format('betas')} needs ≥ 10 values, got {betas_all.shape}"
        )
    betas = betas_all[:10]
    for key, value in (("poses", poses), ("trans", trans), ("betas", betas)):
        if not np.isfinite(value).all():
            raise ValueError(f"{path}: {where.format(key)} contains NaN or infinite values")
    return poses, trans, valid, betas


def _to_camera(
    pose_aa: np.ndarray, trans: np.ndarray, betas: np.ndarray, cams: np.ndarray, body: BodyModel
) -> tuple[np.ndarray, np.ndarray]:
    """Root orientation and SMPL translation moved from 3DPW's world frame into the camera's."""
    with torch.no_grad():
        rest = body.rest_joints(torch.as_tensor(betas, dtype=body.v_template.dtype))
    root, trans = smpl_to_camera(
        pose_aa[:, 0], trans, rest[0].double().numpy(), cams[:, :3, :3], cams[:, :3, 3]
    )
    pose_aa = pose_aa.copy()
    pose_aa[:, 0] = root
    return pose_aa, trans


def read_3dpw_sequence(
    path: str | Path, body: BodyModel | None = None, frame: str = "camera"
) -> list[ThreeDPWPerson]:
    """Read one 3DPW sequence pickle into per-person clips (see the module docstring).

    ``frame``: ``"camera"`` (root orientation and translation in the camera) or ``"world"``
    (3DPW's own world frame, unchanged). ``body`` supplies the rest pelvis for the camera-frame
    translation (default: the built-in body).
    """
    path = Path(path)
    if frame not in ("camera", "world"):
        raise ValueError(f"frame: expected 'camera' or 'world', got {frame!r}")
    data, people, cam_poses, frame_ids, intrinsics = _load_sequence(path)
    N = cam_poses.shape[0]
    sequence = str(data.get("sequence", path.stem))
    per = {k: _per_person(data, k, path, people) for k in _REQUIRED if k != "cam_poses"}
    poses2d = _per_person(data, "poses2d", path, people) if "poses2d" in data else None
    genders = data.get("genders", [""] * people)
    body = body if body is not None else BodyModel.builtin()
    out = []
    for p in range(people):
        poses, trans, valid, betas = _person_arrays(per, p, path, N)
        cams = _repair_cameras(cam_poses, valid, path)
        pose_aa = poses.reshape(N, 24, 3).copy()
        if frame == "camera":
            pose_aa, trans = _to_camera(pose_aa, trans, betas, cams, body)
        kp = None
        if poses2d is not None:
            kp = _array(poses2d[p], path, f"key 'poses2d'[{p}]", (N, 3, 18)).transpose(0, 2, 1)
        name = f"{sequence}_{p}"
        clip = MotionClip(poses=pose_aa, trans=trans, fps=THREEDPW_FPS, source="3dpw",
                          subject=name, name=name, betas=betas)  # fmt: skip
        gender = genders[p] if isinstance(genders, list | tuple) and p < len(genders) else ""
        out.append(ThreeDPWPerson(clip=clip, valid=valid, frame_ids=frame_ids,
                                  cam_poses=cam_poses, intrinsics=intrinsics, keypoints2d=kp,
                                  gender=str(gender)))  # fmt: skip
    return out


def read_3dpw_split(
    root: str | Path, split: str, body: BodyModel | None = None, frame: str = "camera"
) -> list[ThreeDPWPerson]:
    """Every person of ``root/sequenceFiles/<split>/*.pkl`` (split ``train``, ``val``, ``test``)."""
    if split not in _SPLIT_FOLDERS:
        raise ValueError(f"split: expected one of {sorted(_SPLIT_FOLDERS)}, got {split!r}")
    folder = Path(root) / "sequenceFiles" / _SPLIT_FOLDERS[split]
    files = sorted(folder.glob("*.pkl"))
    if not files:
        raise FileNotFoundError(f"no 3DPW sequence files (*.pkl) in {folder}")
    body = body if body is not None else BodyModel.builtin()
    people = [person for f in files for person in read_3dpw_sequence(f, body, frame)]
    log.info(
        "3DPW %s: %d sequences, %d people, %d frames",
        split,
        len(files),
        len(people),
        sum(p.clip.num_frames for p in people),
    )
    return people


# ----------------------------------------------------------------------------------------------
# video=threedpw: the sequence files as a video source

# OpenPose's 18 COCO keypoints, the order of 3DPW's ``poses2d`` (facts of the format).
OPENPOSE18_NAMES = (
    "nose", "neck", "rshoulder", "relbow", "rwrist", "lshoulder", "lelbow", "lwrist", "rhip",
    "rknee", "rankle", "lhip", "lknee", "lankle", "reye", "leye", "rear", "lear",
)  # fmt: skip
_KEYPOINT_CONFIDENCE = 0.3  # VIBE's VIS_THRESH for the keypoints a box is drawn around


def _common14_keypoints(kp18: np.ndarray | None, frames: int) -> np.ndarray:
    """(T, 18, 3) OpenPose pixels + confidence → (T, 14, 3) common-14 by name (head top: 0)."""
    out = np.zeros((frames, len(COMMON14_NAMES), 3))
    if kp18 is None:
        return out
    for k, name in enumerate(COMMON14_NAMES):
        if name in OPENPOSE18_NAMES:
            out[:, k] = kp18[:, OPENPOSE18_NAMES.index(name)]
    return out


def _crop_keypoints(kp: np.ndarray, crop_scale: float) -> tuple[np.ndarray, np.ndarray]:
    """Common-14 pixel keypoints (T, 14, 3) → (crop-normalised keypoints (T, 14, 3), boxes (T, 4)).

    The box of a frame is the square around its keypoints of confidence > 0.3; a frame with none
    borrows the nearest frame's box, and its keypoints keep confidence 0."""
    confident = kp[..., 2] > _KEYPOINT_CONFIDENCE
    has_box = confident.any(axis=1)
    out = np.zeros_like(kp)
    bbox = np.zeros((kp.shape[0], 4))
    if not has_box.any():
        return out, bbox
    boxes = bbox_from_keypoints(kp[has_box, :, :2], scale=1.0, confidence=confident[has_box])
    good = np.flatnonzero(has_box)
    nearest = good[np.abs(np.arange(kp.shape[0])[:, None] - good[None]).argmin(axis=1)]
    bbox = np.empty((kp.shape[0], 4))
    bbox[good] = boxes
    bbox = bbox[nearest]
    out[..., :2] = normalize_to_crop(kp[..., :2], bbox, scale=crop_scale)
    out[..., 2] = np.where(confident, kp[..., 2], 0.0)
    return out, bbox


def _features(root: Path, folder: str, name: str, frames: int) -> np.ndarray:
    path = root / "features" / folder / f"{name}.npy"
    if not path.is_file():
        raise FileNotFoundError(
            f"{path}: no features for 3DPW person {name!r}; 3DPW ships none: save your frame-wise "
            f"backbone's features of its {frames} frames there as a (T, D) float32 array"
        )
    features = np.load(path, mmap_mode="r")
    if features.ndim != 2 or features.shape[0] != frames:
        raise ValueError(f"{path}: expected features of shape ({frames}, D), got {features.shape}")
    return features


def _person_sequence(
    person: ThreeDPWPerson, root: Path, folder: str, body: BodyModel, entry: Mapping[str, Any],
    crop_scale: float,
) -> VideoSequence:  # fmt: skip
    """One person as a :class:`VideoSequence` with camera-frame SMPL labels from ``body``."""
    clip, T = person.clip, person.clip.num_frames
    pose = torch.as_tensor(clip.poses.reshape(T, 24, 3), dtype=torch.float32)
    betas = torch.as_tensor(clip.betas, dtype=torch.float32)
    trans = torch.as_tensor(clip.trans, dtype=torch.float32)
    with torch.no_grad():
        joints14 = body.common14(pose, betas, trans).numpy()
        joints24 = body.joints(pose, betas, trans).numpy()
    kp2d, bbox = _crop_keypoints(_common14_keypoints(person.keypoints2d, T), crop_scale)
    return VideoSequence(
        name=clip.name, dataset="3dpw", subject=clip.subject, fps=clip.fps,
        features=_features(root, folder, clip.name, T), kp2d=kp2d.astype(np.float32),
        w_smpl=np.full(T, float(entry["w_smpl"]), dtype=np.float32),
        w_3d=np.full(T, float(entry["w_3d"]), dtype=np.float32), valid=person.valid.copy(),
        joints3d=joints14.astype(np.float32), joints3d_smpl24=joints24.astype(np.float32),
        pose=clip.poses.reshape(T, 72).astype(np.float32),
        betas=np.tile(clip.betas.astype(np.float32), (T, 1)), trans=clip.trans.astype(np.float32),
        bbox=bbox.astype(np.float32), frame_id=person.frame_ids.copy(),
    )  # fmt: skip


def threedpw_split(
    video_cfg: Mapping[str, Any], split: str, body: BodyModel
) -> dict[str, VideoDatasetPart]:
    """``video=threedpw``: every person of ``{db_dir}/sequenceFiles/<split>/*.pkl`` as one
    ``3dpw`` dataset (camera-frame labels from ``body``, ``valid`` = ``campose_valid``, the
    OpenPose keypoints as common-14 crop keypoints) with the features saved under
    ``{db_dir}/features/<split folder>/<sequence>_<person>.npy``."""
    cfg = dict(plain(video_cfg))
    splits = cfg["splits"]
    if split not in splits:
        raise ValueError(f"video.splits: expected one of {sorted(splits)}, got {split!r}")
    entry = dict(splits[split])
    unknown = sorted(set(entry) - {"stride", "w_smpl", "w_3d"})
    if unknown:
        raise ValueError(f"video.splits.{split}: unknown key(s) {unknown}; expected stride, "
                         "w_smpl, w_3d")  # fmt: skip
    root = Path(cfg["db_dir"])
    people = read_3dpw_split(root, split, body=body, frame="camera")
    folder = _SPLIT_FOLDERS[split]
    sequences = [_person_sequence(p, root, folder, body, entry, float(cfg["crop_scale"]))
                 for p in people]  # fmt: skip
    return {"3dpw": VideoDatasetPart(name="3dpw", sequences=sequences, stride=int(entry["stride"]))}
