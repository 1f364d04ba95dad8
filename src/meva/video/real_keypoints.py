"""Keypoint training data for real video (issue #31, point 2): ``video=real_keypoints``.

The benchmark's keypoint input is the built-in body's own joints, filmed by two camera families
at 30 fps, with white noise of 0.02 crop units and confidences uniform in [0.6, 1]. Real input
differs in each of these, so this source films the motion corpus (``motion=mocap``: real people's
motion) differently:

- **bodies** of sampled proportions: per sequence, each of the body's 10 shape coefficients is
  drawn from N(0, ``betas_std``²), clipped to ± ``betas_clip`` (the built-in body's coefficients
  are symmetric design changes: size, girth, leg length, shoulder and hip width, arm length,
  torso length and depth, limb girth, head size; :mod:`meva.geometry.builtin_body`);
- **cameras** sampled to cover phone and tripod video: portrait or landscape, the image's long
  side and aspect, a focal length as a fraction of the long side, distance, height (the camera
  aims at the pelvis, so height and distance set the elevation), heading, a slow orbit, handheld
  (following the subject) or still;
- **frame rates**: each sequence is filmed at a rate drawn from ``source_fps`` and its detections
  resampled to the model's ``fps`` exactly as ``stage=predict`` resamples a real video's
  (linear interpolation; a joint counts as seen where both neighbours saw it);
- **a detector's errors** (``detector.errors``): ``real``, the measured model of
  :mod:`meva.video.detector_errors` (bias, correlated and white error, confidences, dropouts,
  left/right swaps) with its definitional offsets (``detector.offsets``: the detector's hips and
  neck against the body's joints); ``benchmark``, the benchmark's simulated detector; ``none``,
  exact detections of confidence 1. The crop box is the detections' (1.2 × their extent), as at
  predict time.

Each sequence carries its features (the 42-vector of the crop-normalised detections,
:func:`~meva.video.keypoint_features.keypoint_vector`) and every 3D label (camera frame, at the
model's rate): the 2D labels are the body's true joints in the same crop. Splits: the motion
corpus's ``train`` / ``val`` / ``test`` performers, one dataset per ``splits`` entry. Nothing is
cached: a split is a few seconds of posing and projecting.
"""

from __future__ import annotations

import dataclasses
import logging
import math
import zlib
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch
from omegaconf import DictConfig

from meva.geometry.body import BodyModel, build_body_model
from meva.geometry.body_arrays import NUM_BETAS
from meva.motion.clip import MotionClip
from meva.motion.corpus import load_corpus
from meva.motion.resample import resample_clip, resample_poses, resample_times
from meva.plain_config import plain
from meva.video.camera import (
    CameraIntrinsics,
    CameraPlacement,
    bbox_from_keypoints,
    camera_track,
    normalize_to_crop,
    project_points,
    smpl_to_camera,
)
from meva.video.dataset import VideoDatasetPart, VideoSequence
from meva.video.detector_errors import REAL_DETECTOR, detector_joints_3d
from meva.video.keypoint_features import DETECTOR_CONFIDENCE, DETECTOR_NOISE, keypoint_vector
from meva.video.predict_input import sample_frames

__all__ = [
    "ERROR_MODELS",
    "DatasetSpec",
    "RealKeypointConfig",
    "film_real_sequence",
    "real_keypoint_split",
    "resample_detections",
    "sample_betas",
    "sample_intrinsics",
    "sample_placement",
]

log = logging.getLogger(__name__)

ERROR_MODELS = ("real", "benchmark", "none")


def _pair(value: Any, name: str, positive: bool = False) -> tuple[float, float]:
    lo, hi = (float(v) for v in value)
    if lo > hi or (positive and lo <= 0):
        raise ValueError(f"video.{name}: expected [low, high] with low <= high"
                         f"{' and low > 0' if positive else ''}, got {list(value)}")  # fmt: skip
    return lo, hi


@dataclass(frozen=True)
class DatasetSpec:
    """One dataset of a split: ``sequences`` of up to ``frames`` model frames, training
    ``stride``, loss weights ``w_smpl`` / ``w_3d``."""

    sequences: int
    frames: int
    stride: int
    w_smpl: float
    w_3d: float


def _dataset(where: str, entry: Mapping[str, Any]) -> DatasetSpec:
    keys = ("sequences", "frames", "stride", "w_smpl", "w_3d")
    missing = [k for k in keys if k not in entry]
    if missing:
        raise ValueError(f"{where}: expected the keys {list(keys)}, missing {missing} (an "
                         "experiment's splits for another video source?)")  # fmt: skip
    spec = DatasetSpec(int(entry["sequences"]), int(entry["frames"]), int(entry["stride"]),
                       float(entry["w_smpl"]), float(entry["w_3d"]))  # fmt: skip
    if spec.sequences < 1 or spec.frames < 2 or spec.stride < 1:
        raise ValueError(f"{where}: expected sequences >= 1, frames >= 2 and stride >= 1")
    return spec


@dataclass(frozen=True)
class RealKeypointConfig:
    """``conf/video/real_keypoints.yaml`` parsed and checked (module docstring)."""

    seed: int
    fps: float
    bbox_scale: float
    betas_std: float
    betas_clip: float
    source_fps: tuple[float, ...]
    portrait: float
    long_side: tuple[int, ...]
    aspect: float
    focal_fraction: tuple[float, float]
    distance: tuple[float, float]
    height: tuple[float, float]
    heading_deg: tuple[float, float]
    pan_deg_per_s: tuple[float, float]
    follow: float
    follow_seconds: float
    errors: str
    offsets: bool
    splits: dict[str, dict[str, DatasetSpec]]

    @classmethod
    def from_cfg(cls, video: Mapping[str, Any]) -> RealKeypointConfig:
        """Read ``cfg.video`` (errors name the key and what was expected)."""
        cam, det = video["camera"], video["detector"]
        errors = str(det["errors"])
        if errors not in ERROR_MODELS:
            raise ValueError(f"video.detector.errors: expected one of {list(ERROR_MODELS)}, got "
                             f"{errors!r}")  # fmt: skip
        source_fps = tuple(float(f) for f in cam["source_fps"])
        if not source_fps or min(source_fps) <= 0:
            raise ValueError(f"video.camera.source_fps: expected frame rates > 0, got "
                             f"{list(cam['source_fps'])}")  # fmt: skip
        for name in ("portrait", "follow"):
            if not 0.0 <= float(cam[name]) <= 1.0:
                raise ValueError(f"video.camera.{name}: expected a probability, got {cam[name]}")
        splits = {split: {name: _dataset(f"video.splits.{split}.{name}", d)
                          for name, d in parts.items()}
                  for split, parts in video["splits"].items()}  # fmt: skip
        config = cls(
            seed=int(video["seed"]), fps=float(video["fps"]),
            bbox_scale=float(video["bbox_scale"]),
            betas_std=float(video["proportions"]["betas_std"]),
            betas_clip=float(video["proportions"]["betas_clip"]), source_fps=source_fps,
            portrait=float(cam["portrait"]), long_side=tuple(int(s) for s in cam["long_side"]),
            aspect=float(cam["aspect"]),
            focal_fraction=_pair(cam["focal_fraction"], "camera.focal_fraction", True),
            distance=_pair(cam["distance"], "camera.distance", True),
            height=_pair(cam["height"], "camera.height"),
            heading_deg=_pair(cam["heading_deg"], "camera.heading_deg"),
            pan_deg_per_s=_pair(cam["pan_deg_per_s"], "camera.pan_deg_per_s"),
            follow=float(cam["follow"]), follow_seconds=float(cam["follow_seconds"]),
            errors=errors, offsets=bool(det["offsets"]), splits=splits,
        )  # fmt: skip
        if not config.fps > 0 or not config.aspect >= 1 or not config.betas_std >= 0:
            raise ValueError("video.fps > 0, video.camera.aspect >= 1 and "
                             "video.proportions.betas_std >= 0 expected")  # fmt: skip
        return config


def sample_intrinsics(rng: np.random.Generator, cfg: RealKeypointConfig) -> CameraIntrinsics:
    """One camera's image and lens: portrait with probability ``portrait``, a long side from
    ``long_side``, the short one by ``aspect``, focal length ``focal_fraction`` × the long side."""
    long = int(rng.choice(cfg.long_side))
    short = round(long / cfg.aspect)
    portrait = rng.random() < cfg.portrait
    width, height = (short, long) if portrait else (long, short)
    return CameraIntrinsics(rng.uniform(*cfg.focal_fraction) * long, width, height)


def sample_placement(rng: np.random.Generator, cfg: RealKeypointConfig) -> CameraPlacement:
    """Where the camera stands: distance, height, heading, orbit, handheld (following) or still."""
    return CameraPlacement(
        distance=rng.uniform(*cfg.distance), height=rng.uniform(*cfg.height),
        heading=math.radians(rng.uniform(*cfg.heading_deg)),
        pan_rate=math.radians(rng.uniform(*cfg.pan_deg_per_s)),
        follow=bool(rng.random() < cfg.follow), follow_seconds=cfg.follow_seconds,
    )  # fmt: skip


def sample_betas(rng: np.random.Generator, cfg: RealKeypointConfig) -> np.ndarray:
    """One body's shape (10,): N(0, betas_std²) per coefficient, clipped to ± betas_clip."""
    return np.clip(cfg.betas_std * rng.standard_normal(NUM_BETAS), -cfg.betas_clip,
                   cfg.betas_clip).astype(np.float32)  # fmt: skip


def _detections(
    true_px: np.ndarray,
    joints_cam: np.ndarray,
    intrinsics: CameraIntrinsics,
    fps: float,
    cfg: RealKeypointConfig,
    rng: np.random.Generator,
) -> np.ndarray:
    """What the configured detector reports (T, 14, 3) pixels + confidence (module docstring)."""
    if cfg.errors == "none":
        return np.concatenate([true_px, np.ones((*true_px.shape[:2], 1))], axis=-1)
    side = bbox_from_keypoints(true_px, cfg.bbox_scale)[:, 2]
    if cfg.errors == "benchmark":  # the benchmark's detector: white crop-unit noise
        xy = true_px + DETECTOR_NOISE * side[:, None, None] / 2 * rng.standard_normal(
            true_px.shape)  # fmt: skip
        conf = rng.uniform(*DETECTOR_CONFIDENCE, size=true_px.shape[:2])
        return np.concatenate([xy, conf[..., None]], axis=-1)
    where = project_points(detector_joints_3d(joints_cam, REAL_DETECTOR), intrinsics) \
        if cfg.offsets else true_px  # fmt: skip
    kp = REAL_DETECTOR.detect(where, fps, rng, unit=side).keypoints
    blind = (kp[..., 2] > 0).sum(axis=1) < 2  # a box needs two seen joints: the detector keeps
    kp[blind, :, 2] = np.maximum(kp[blind, :, 2], 0.05)  # them, unsure, where it lost all
    return kp


def resample_detections(kp: np.ndarray, boxes: np.ndarray, positions: np.ndarray
                        ) -> tuple[np.ndarray, np.ndarray]:  # fmt: skip
    """Detections (T, 14, 3) and boxes (T, 4) at fractional frame ``positions`` as
    :func:`meva.video.predict_input.resample` does it: positions and boxes linearly, a joint's
    confidence the smaller of its two neighbours'."""
    out = sample_frames(kp, positions)
    lo = np.floor(positions).astype(np.int64)
    hi = np.minimum(lo + 1, len(kp) - 1)
    out[..., 2] = np.minimum(kp[lo, :, 2], kp[hi, :, 2])
    return out, sample_frames(boxes, positions)


def film_real_sequence(clip: MotionClip, start: int, frames: int, betas: np.ndarray,
                       body: BodyModel, cfg: RealKeypointConfig, rng: np.random.Generator,
                       source_fps: float) -> dict[str, np.ndarray]:  # fmt: skip
    """Film ``frames`` frames of ``clip`` (at the model's rate) from frame ``start``, resampled
    to ``source_fps`` and filmed there; returns the sequence's arrays at the model's rate:
    ``features`` (T, 42), ``kp2d`` (T, 14, 3), ``bbox``, ``joints3d``, ``joints3d_smpl24``,
    ``pose`` (T, 72), ``betas``, ``trans``, all camera frame, float32."""
    segment = dataclasses.replace(clip, poses=clip.poses[start : start + frames],
                                  trans=clip.trans[start : start + frames])  # fmt: skip
    source = resample_clip(segment, source_fps)
    count = source.num_frames
    pose = source.poses.astype(np.float64)
    trans = source.trans.astype(np.float64)
    betas_t = torch.as_tensor(betas, dtype=torch.float32)
    with torch.no_grad():
        pelvis = body.joints(torch.from_numpy(pose).float(), betas_t,
                             torch.from_numpy(trans).float())[:, 0].double().numpy()  # fmt: skip
        rest_pelvis = body.rest_joints(betas_t)[0].double().numpy()
    intrinsics = sample_intrinsics(rng, cfg)
    track = camera_track(sample_placement(rng, cfg), pelvis, source_fps, intrinsics)
    root_cam, trans_cam = smpl_to_camera(pose[:, 0], trans, rest_pelvis, track.rotation,
                                         track.translation)  # fmt: skip
    pose_cam = pose.copy()
    pose_cam[:, 0] = root_cam
    with torch.no_grad():
        pose_t, trans_t = torch.from_numpy(pose_cam).float(), torch.from_numpy(trans_cam).float()
        joints24 = body.joints(pose_t, betas_t, trans_t).double().numpy()
        joints14 = body.common14(pose_t, betas_t, trans_t).double().numpy()
    true_px = project_points(joints14, intrinsics)
    detected = _detections(true_px, joints14, intrinsics, source_fps, cfg, rng)
    boxes = bbox_from_keypoints(detected[..., :2], cfg.bbox_scale, confidence=detected[..., 2])
    positions = resample_times(count, source_fps, cfg.fps)
    det, det_boxes = resample_detections(detected, boxes, positions)
    crop = np.concatenate([normalize_to_crop(det[..., :2], det_boxes), det[..., 2:]], axis=-1)
    labels = normalize_to_crop(sample_frames(true_px, positions), det_boxes)
    pose_m, trans_m = resample_poses(pose_cam, trans_cam, positions)
    n = len(positions)
    return {
        "features": keypoint_vector(crop),
        "kp2d": np.concatenate([labels, np.ones((n, 14, 1))], axis=-1).astype(np.float32),
        "bbox": det_boxes.astype(np.float32),
        "joints3d": sample_frames(joints14, positions).astype(np.float32),
        "joints3d_smpl24": sample_frames(joints24, positions).astype(np.float32),
        "pose": pose_m.reshape(n, 72).astype(np.float32),
        "betas": np.tile(np.asarray(betas, dtype=np.float32), (n, 1)),
        "trans": trans_m.astype(np.float32),
    }


def _stable(*parts: object) -> int:
    return zlib.crc32("/".join(map(str, parts)).encode())


def real_keypoint_split(cfg: DictConfig, split: str) -> dict[str, VideoDatasetPart]:
    """The datasets of ``split`` for a composed root config with ``video=real_keypoints``."""
    config = RealKeypointConfig.from_cfg(plain(cfg.video))
    if split not in config.splits:
        raise ValueError(f"split: expected one of {sorted(config.splits)}, got {split!r}")
    clips = [resample_clip(c, config.fps) for c in
             load_corpus(cfg.motion, split, Path(str(cfg.paths.cache_dir)))]  # fmt: skip
    if not clips:
        raise ValueError(f"split {split!r}: the motion corpus returned no clips")
    body = build_body_model(**plain(cfg.body))
    parts = {}
    for name, spec in config.splits[split].items():
        rng = np.random.default_rng([config.seed, _stable("plan", split, name)])
        order = rng.permutation(len(clips))
        sequences = []
        for i in range(spec.sequences):
            clip = clips[int(order[i % len(clips)])]
            frames = min(spec.frames, clip.num_frames)
            start = int(rng.integers(0, clip.num_frames - frames + 1))
            seq_rng = np.random.default_rng([config.seed, _stable("film", split, name), i])
            betas = sample_betas(seq_rng, config)
            source_fps = float(seq_rng.choice(config.source_fps))
            arrays = film_real_sequence(clip, start, frames, betas, body, config, seq_rng,
                                        source_fps)  # fmt: skip
            n = len(arrays["features"])
            sequences.append(VideoSequence(
                name=f"{i:04d}_{clip.subject}_{clip.name}", dataset=name, fps=config.fps,
                w_smpl=np.full(n, spec.w_smpl, np.float32), w_3d=np.full(n, spec.w_3d, np.float32),
                valid=np.ones(n, np.float32), subject=clip.subject, **arrays,
            ))  # fmt: skip
        parts[name] = VideoDatasetPart(name, sequences, spec.stride)
        log.info("video=real_keypoints %s/%s: %d sequences, %d frames (errors %s, offsets %s)",
                 split, name, len(sequences), parts[name].num_frames, config.errors,
                 config.offsets)  # fmt: skip
    return parts
