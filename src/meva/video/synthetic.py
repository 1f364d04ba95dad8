"""The simulated video benchmark: motion clips filmed by a simulated camera (``video=synthetic``).

Each sequence films one motion clip (any corpus: ``motion=synthetic``, CMU BVH, AMASS) as a
3DPW/H36M-style database would store it (see :mod:`meva.video.dataset` for the schema):

1. the performer's shape ``betas`` (the clip's own, else drawn once per subject from a hash of
   its name, so a subject keeps its body across clips and splits never share one);
2. a camera (:mod:`meva.video.camera`): distance, height, heading, optional pan; ``follow``
   cameras trail the subject like 3DPW's handheld phone, fixed ones stand like H36M's;
3. the labels: camera-frame SMPL pose (root rotated into the OpenCV camera, +Y down), betas,
   camera-frame ``trans``, SMPL-24 and common-14 joints from the body model evaluated in the camera
   frame, perspective keypoints, a square box around them (``bbox_scale`` 1.2) and the
   crop-normalised keypoints;
4. the evidence a photograph would carry, corrupted as real footage is: per-frame Gaussian noise
   on the pose and keypoint evidence (the cause of frame-wise jitter) plus, where configured, a
   temporally correlated AR(1) part (:mod:`meva.video.noise`), **occlusion segments**
   (runs of frames where one limb group's evidence is replaced by an unrelated occluder and its
   2D label loses its confidence), and a per-sequence **appearance** code;
5. features = :class:`~meva.video.backbone.FrozenBackbone` (evidence) + per-frame feature noise
   (white, plus the optional correlated part).

``kind: 2d`` sequences keep only detector-like keypoints (label noise, confidences in
[0.6, 1], occluded joints at 0) and the features — the InstaVariety/PennAction stand-ins.
Flavours ``wild`` (follow camera, pan, strong noise and occlusion; the 3DPW stand-in) and
``studio`` (fixed cameras, mild noise; the H36M stand-in) set cameras and corruption.

Generation is deterministic: every random draw comes from ``numpy.random.default_rng`` seeded by
(``seed``, split, dataset, sequence index). Each split is generated once into
``<cache_dir>/video/synthetic-<key>/<split>/`` as ``.npy`` arrays over all frames (memory-mapped
on load) plus ``index.json``; the key hashes the video, motion and body configs and
:data:`FORMAT_VERSION`.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import logging
import os
import shutil
import tempfile
import zlib
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np
import torch
from omegaconf import DictConfig
from tqdm import tqdm

from meva.geometry.body import BodyModel, build_body_model
from meva.geometry.rotations import aa_to_rot6d, quat_to_rotmat, rotmat_to_rot6d
from meva.motion.clip import MotionClip
from meva.motion.corpus import load_corpus
from meva.motion.resample import resample_clip
from meva.plain_config import plain
from meva.video.backbone import FrozenBackbone
from meva.video.camera import (
    CameraIntrinsics,
    CameraPlacement,
    bbox_from_keypoints,
    camera_track,
    normalize_to_crop,
    project_points,
    smpl_to_camera,
)
from meva.video.dataset import NUM_KEYPOINTS, VideoDatasetPart, VideoSequence
from meva.video.noise import correlated_noise
from meva.video.synthetic_config import (
    CORRELATED_CHANNELS,
    CameraRanges,
    Flavour,
    NoiseLevels,
    OcclusionSpec,
    SyntheticVideoConfig,
)

__all__ = [
    "FORMAT_VERSION",
    "LIMB_GROUPS",
    "SyntheticVideo",
    "SyntheticVideoConfig",
    "film_clip",
]

log = logging.getLogger(__name__)

# Bump when the generated data changes for the same config (invalidates every cache entry).
FORMAT_VERSION = 2

# Occludable limb groups: (SMPL-24 joints whose rotation evidence is corrupted,
# common-14 keypoints whose 2D evidence is corrupted and whose labels lose confidence).
LIMB_GROUPS: Mapping[str, tuple[tuple[int, ...], tuple[int, ...]]] = {
    "left_arm": ((16, 18, 20, 22), (10, 11)),
    "right_arm": ((17, 19, 21, 23), (7, 6)),
    "left_leg": ((1, 4, 7, 10), (4, 5)),
    "right_leg": ((2, 5, 8, 11), (1, 0)),
    "legs": ((1, 2, 4, 5, 7, 8, 10, 11), (0, 1, 4, 5)),
}
_DETECTOR_CONFIDENCE = (0.6, 1.0)
_ARRAYS_3D = ("joints3d", "joints3d_smpl24", "pose", "betas", "trans")


# ----------------------------------------------------------------------------------------------
# Filming one clip


def _stable_int(*parts: object) -> int:
    """A seed from strings/ints that is stable across processes (unlike ``hash``)."""
    return zlib.crc32("/".join(map(str, parts)).encode())


def subject_betas(subject: str, seed: int, std: float) -> np.ndarray:
    """The shape (10,) of a subject without one: N(0, std²), seeded by the subject's name."""
    rng = np.random.default_rng([seed, _stable_int("betas", subject)])
    return (std * rng.standard_normal(10)).astype(np.float32)


def _random_rot6d(rng: np.random.Generator, count: int) -> np.ndarray:
    """``count`` uniformly random rotations as 6D (count, 6)."""
    quat = torch.from_numpy(rng.standard_normal((count, 4)))
    return rotmat_to_rot6d(quat_to_rotmat(quat)).numpy()


def _occlude(
    rng: np.random.Generator,
    spec: OcclusionSpec,
    pose6d: np.ndarray,
    keypoints: np.ndarray,
) -> np.ndarray:
    """Corrupt evidence in place over random segments; returns the occluded joints (T, 14)."""
    T = pose6d.shape[0]
    occluded = np.zeros((T, NUM_KEYPOINTS), dtype=bool)
    target = rng.uniform(*spec.rate) * T
    groups = list(LIMB_GROUPS.values())
    for _ in range(1000):
        if occluded.any(axis=1).sum() >= target:
            break
        length = min(int(rng.integers(spec.segment_frames[0], spec.segment_frames[1] + 1)), T)
        start = int(rng.integers(0, T - length + 1))
        rotations, joints = groups[int(rng.integers(len(groups)))]
        frames = slice(start, start + length)
        rows = np.asarray(rotations)
        occluder = _random_rot6d(rng, rows.size)
        block = pose6d[frames].reshape(length, 24, 6)
        block[:, rows] = (1 - spec.strength) * block[:, rows] + spec.strength * occluder
        pose6d[frames] = block.reshape(length, 144)
        cols = np.asarray(joints)
        point = rng.uniform(-0.5, 0.5, size=(cols.size, 2))
        keypoints[frames, cols] = (1 - spec.strength) * keypoints[
            frames, cols
        ] + spec.strength * point
        occluded[frames, cols] = True
    return occluded


def _placement(rng: np.random.Generator, cam: CameraRanges) -> CameraPlacement:
    return CameraPlacement(
        distance=rng.uniform(*cam.distance),
        height=rng.uniform(*cam.height),
        heading=np.deg2rad(rng.uniform(*cam.heading_deg)),
        pan_rate=np.deg2rad(rng.uniform(*cam.pan_deg_per_s)),
        follow=cam.follow,
        follow_seconds=cam.follow_seconds,
    )


class _Filmed(NamedTuple):
    """One clip seen by the camera: camera-frame pose, translation, joints and their image."""

    pose: np.ndarray  # (T, 24, 3) axis-angle, camera-frame root
    trans: np.ndarray  # (T, 3)
    joints24: np.ndarray  # (T, 24, 3)
    joints14: np.ndarray  # (T, 14, 3)
    bbox: np.ndarray  # (T, 4)
    kp_norm: np.ndarray  # (T, 14, 2) crop-normalised keypoints


def _film(
    pose: np.ndarray,
    trans: np.ndarray,
    betas: np.ndarray,
    fps: float,
    camera: CameraRanges,
    body: BodyModel,
    bbox_scale: float,
    rng: np.random.Generator,
) -> _Filmed:
    """Place a camera (one draw from ``rng``), move the body into its frame and project it."""
    betas_t = torch.as_tensor(betas, dtype=torch.float32)
    with torch.no_grad():
        pose_w, trans_w = torch.from_numpy(pose).float(), torch.from_numpy(trans).float()
        pelvis_world = body.joints(pose_w, betas_t, trans_w)[:, 0].double().numpy()
        rest_pelvis = body.rest_joints(betas_t)[0].double().numpy()
    intrinsics = CameraIntrinsics(camera.focal_px, *camera.image_size)
    track = camera_track(_placement(rng, camera), pelvis_world, fps, intrinsics)
    root_cam, trans_cam = smpl_to_camera(
        pose[:, 0], trans, rest_pelvis, track.rotation, track.translation
    )
    pose_cam = pose.copy()
    pose_cam[:, 0] = root_cam
    pose_t = torch.from_numpy(pose_cam).float()
    trans_t = torch.from_numpy(trans_cam).float()
    with torch.no_grad():
        joints24 = body.joints(pose_t, betas_t, trans_t).double().numpy()
        joints14 = body.common14(pose_t, betas_t, trans_t).double().numpy()
    pixels = project_points(joints14, intrinsics)
    bbox = bbox_from_keypoints(pixels, scale=bbox_scale)
    return _Filmed(pose_cam, trans_cam, joints24, joints14, bbox, normalize_to_crop(pixels, bbox))


def _correlated_draws(
    noise: NoiseLevels, shapes: Mapping[str, tuple[int, ...]], rng: np.random.Generator
) -> dict[str, np.ndarray]:
    """The AR(1) components of the channels whose ``noise.correlated`` amplitude is non-zero.

    They come from one child stream of ``rng`` (``Generator.spawn``, which leaves ``rng``'s own
    draws unchanged), spawned only when some amplitude is non-zero, channels drawn in the order
    of :data:`CORRELATED_CHANNELS`: switching them on moves no camera, white-noise, occlusion or
    appearance draw, and with every amplitude 0 nothing is drawn at all.
    """
    active = [c for c in CORRELATED_CHANNELS if noise.correlated[c].amplitude > 0]
    if not active:
        return {}
    child = rng.spawn(1)[0]
    return {
        c: correlated_noise(
            child, shapes[c], noise.correlated[c].amplitude, noise.correlated[c].frames
        )
        for c in active
    }


def _features(
    filmed: _Filmed, flavour: Flavour, backbone: FrozenBackbone, rng: np.random.Generator
) -> tuple[np.ndarray, np.ndarray]:
    """The corrupted evidence through the frozen backbone: (features (T, D), occluded (T, 14)).

    Each channel's noise is white (``noise.<channel>``, a fresh draw per frame) plus, where
    configured, a temporally correlated AR(1) part (``noise.correlated.<channel>``)."""
    noise, T = flavour.noise, filmed.pose.shape[0]
    shapes = {"pose": (T, 144), "keypoints": filmed.kp_norm.shape,
              "feature": (T, backbone.feature_dim)}  # fmt: skip
    correlated = _correlated_draws(noise, shapes, rng)
    pose_evidence = aa_to_rot6d(torch.from_numpy(filmed.pose)).numpy().reshape(T, 144)
    pose_evidence += noise.pose * rng.standard_normal(pose_evidence.shape)
    kp_evidence = filmed.kp_norm + noise.keypoints * rng.standard_normal(filmed.kp_norm.shape)
    if "pose" in correlated:
        pose_evidence += correlated["pose"]
    if "keypoints" in correlated:
        kp_evidence += correlated["keypoints"]
    occluded = _occlude(rng, flavour.occlusion, pose_evidence, kp_evidence)
    appearance = flavour.appearance_strength * rng.standard_normal(backbone.appearance_dim)
    features = backbone(pose_evidence, kp_evidence, appearance)
    features += (noise.feature * rng.standard_normal(features.shape)).astype(np.float32)
    if "feature" in correlated:
        features += correlated["feature"].astype(np.float32)
    return features, occluded


def _keypoints(
    filmed: _Filmed, occluded: np.ndarray, kind: str, detector_noise: float,
    rng: np.random.Generator,
) -> np.ndarray:  # fmt: skip
    """(T, 14, 3) keypoint labels: the true ones with confidence 1 for 3D sequences, detector-like
    ones (noisy, random confidence, 0 where occluded) for 2D-only sequences."""
    kp_norm = filmed.kp_norm
    T = kp_norm.shape[0]
    if kind == "3d":
        return np.concatenate([kp_norm, np.ones((T, NUM_KEYPOINTS, 1))], axis=2)
    detected = kp_norm + detector_noise * rng.standard_normal(kp_norm.shape)
    confidence = rng.uniform(*_DETECTOR_CONFIDENCE, size=(T, NUM_KEYPOINTS, 1))
    return np.concatenate([detected, np.where(occluded[..., None], 0.0, confidence)], axis=2)


def film_clip(
    clip: MotionClip,
    start: int,
    num_frames: int,
    betas: np.ndarray,
    flavour: Flavour,
    kind: str,
    body: BodyModel,
    backbone: FrozenBackbone,
    bbox_scale: float,
    rng: np.random.Generator,
) -> dict[str, np.ndarray]:
    """Film frames [start, start + num_frames) of ``clip``; returns the per-frame arrays.

    Keys: ``features`` (T, D), ``kp2d`` (T, 14, 3), ``bbox`` (T, 4), ``occluded`` (T, 14) and,
    for ``kind == "3d"``, ``joints3d`` (T, 14, 3), ``joints3d_smpl24`` (T, 24, 3), ``pose``
    (T, 72), ``betas`` (T, 10), ``trans`` (T, 3) — all camera frame, float32. ``rng`` draws, in
    order, the camera, the evidence noise, occlusion and appearance, then the detector noise; the
    correlated noise parts come from a child stream of it (:func:`_correlated_draws`).
    """
    if not 0 <= start < start + num_frames <= clip.num_frames:
        raise ValueError(
            f"clip {clip.source}/{clip.name}: frames [{start}, {start + num_frames}) are outside "
            f"its {clip.num_frames} frames"
        )
    T = num_frames
    pose = clip.poses[start : start + T].astype(np.float64)
    trans = clip.trans[start : start + T].astype(np.float64)
    filmed = _film(pose, trans, betas, clip.fps, flavour.camera, body, bbox_scale, rng)
    features, occluded = _features(filmed, flavour, backbone, rng)
    kp2d = _keypoints(filmed, occluded, kind, flavour.noise.detector, rng)
    out = {
        "features": features.astype(np.float32),
        "kp2d": kp2d.astype(np.float32),
        "bbox": filmed.bbox.astype(np.float32),
        "occluded": occluded,
    }
    if kind == "3d":
        out.update(
            joints3d=filmed.joints14.astype(np.float32),
            joints3d_smpl24=filmed.joints24.astype(np.float32),
            pose=filmed.pose.reshape(T, 72).astype(np.float32),
            betas=np.tile(np.asarray(betas, dtype=np.float32), (T, 1)),
            trans=filmed.trans.astype(np.float32),
        )
    return out


@dataclass(frozen=True)
class _Planned:
    """One sequence to film: which clip, which frames, with which seed."""

    dataset: str
    index: int
    clip: int
    start: int
    frames: int


def _array_specs(feature_dim: int) -> dict[str, tuple[tuple[int, ...], type]]:
    """Per-frame shape and dtype of every cached array."""
    return {
        "features": ((feature_dim,), np.float32),
        "kp2d": ((NUM_KEYPOINTS, 3), np.float32),
        "bbox": ((4,), np.float32),
        "occluded": ((NUM_KEYPOINTS,), np.bool_),
        "joints3d": ((NUM_KEYPOINTS, 3), np.float32),
        "joints3d_smpl24": ((24, 3), np.float32),
        "pose": ((72,), np.float32),
        "betas": ((10,), np.float32),
        "trans": ((3,), np.float32),
    }


def _canonical(value: Any) -> str:
    return json.dumps(value, sort_keys=True, separators=(",", ":"), default=str)


class SyntheticVideo:
    """The simulated benchmark for one config: splits on demand, generated once and cached.

    ``clips_for_split(split)`` supplies the motion clips of a split (e.g. ``load_corpus`` of the
    motion config); ``motion_key`` and ``body_key`` describe them and the body for the cache key.
    """

    def __init__(
        self,
        config: SyntheticVideoConfig,
        body: BodyModel,
        clips_for_split: Callable[[str], list[MotionClip]],
        cache_dir: str | Path,
        motion_key: Mapping[str, Any],
        body_key: Mapping[str, Any],
    ) -> None:
        self.config = config
        self.body = body
        self._clips_for_split = clips_for_split
        self.cache_dir = Path(cache_dir)
        self._motion_key = dict(motion_key)
        self._body_key = dict(body_key)
        self._backbone: FrozenBackbone | None = None

    def cache_key(self, split: str) -> str:
        """16 hex digits over the format version, the configs and the split."""
        doc = {
            "format": FORMAT_VERSION,
            "video": dataclasses.asdict(self.config),
            "motion": self._motion_key,
            "body": self._body_key,
            "split": split,
        }
        return hashlib.sha256(_canonical(doc).encode()).hexdigest()[:16]

    def split_dir(self, split: str) -> Path:
        """Where ``split`` is cached."""
        return self.cache_dir / "video" / f"synthetic-{self.cache_key(split)}" / split

    def split(self, split: str) -> dict[str, VideoDatasetPart]:
        """The datasets of ``split`` (``train``, ``val``, ``test``), generating them if needed."""
        if split not in self.config.splits:
            raise ValueError(f"split: expected one of {sorted(self.config.splits)}, got {split!r}")
        folder = self.split_dir(split)
        if not (folder / "index.json").is_file():
            self._generate(split, folder)
        return self._load(split, folder)

    # ------------------------------------------------------------------ generation

    def _plan(self, split: str, clips: list[MotionClip]) -> list[_Planned]:
        plan = []
        for name, spec in self.config.splits[split].items():
            rng = np.random.default_rng([self.config.seed, _stable_int("plan", split, name)])
            order = rng.permutation(len(clips))
            for i in range(spec.sequences):
                c = int(order[i % len(clips)])
                n = clips[c].num_frames
                frames = min(spec.frames, n)
                start = int(rng.integers(0, n - frames + 1))
                plan.append(_Planned(name, i, c, start, frames))
        return plan

    def _clips(self, split: str) -> list[MotionClip]:
        clips = self._clips_for_split(split)
        if not clips:
            raise ValueError(f"split {split!r}: the motion corpus returned no clips")
        return [
            c if np.isclose(c.fps, self.config.fps) else resample_clip(c, self.config.fps)
            for c in clips
        ]

    def _film_planned(
        self, split: str, planned: _Planned, clip: MotionClip
    ) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
        """Film one planned sequence; returns its arrays and its ``index.json`` entry."""
        cfg = self.config
        spec = cfg.splits[split][planned.dataset]
        betas = (
            clip.betas.astype(np.float32)
            if clip.betas is not None
            else subject_betas(clip.subject, cfg.seed, cfg.betas_std)
        )
        seed = [cfg.seed, _stable_int("film", split, planned.dataset), planned.index]
        if self._backbone is None:
            self._backbone = cfg.make_backbone()
        filmed = film_clip(
            clip, planned.start, planned.frames, betas, cfg.flavours[spec.flavour], spec.kind,
            self.body, self._backbone, cfg.bbox_scale, np.random.default_rng(seed),
        )  # fmt: skip
        entry = {
            "name": f"{planned.index:04d}_{clip.subject}_{clip.name}",
            "dataset": planned.dataset,
            "subject": clip.subject,
            "clip": clip.name,
            "clip_start": planned.start,
            "has_3d": spec.kind == "3d",
        }
        return filmed, entry

    def _write(
        self, split: str, folder: Path, clips: list[MotionClip], plan: list[_Planned]
    ) -> None:
        """Film every planned sequence straight into ``.npy`` memmaps under ``folder``."""
        total = sum(p.frames for p in plan)
        arrays = {
            k: np.lib.format.open_memmap(folder / f"{k}.npy", "w+", dtype, (total, *shape))
            for k, (shape, dtype) in _array_specs(self.config.feature_dim).items()
        }
        log.info(
            "Filming split %r: %d sequences, %d frames <video.feature_dim=%d>",
            split, len(plan), total, self.config.feature_dim,
        )  # fmt: skip
        index, offset = [], 0
        for planned in tqdm(plan, desc=f"video {split}", unit="seq", disable=None):
            filmed, entry = self._film_planned(split, planned, clips[planned.clip])
            stop = offset + planned.frames
            for key, value in filmed.items():
                arrays[key][offset:stop] = value
            index.append({**entry, "start": offset, "stop": stop})
            offset = stop
        for array in arrays.values():
            array.flush()
        (folder / "index.json").write_text(json.dumps({"sequences": index}, indent=1))

    def _generate(self, split: str, folder: Path) -> None:
        """Generate ``split`` into a temporary folder and rename it into place (atomic)."""
        clips = self._clips(split)
        plan = self._plan(split, clips)
        folder.parent.mkdir(parents=True, exist_ok=True)
        tmp = Path(tempfile.mkdtemp(prefix=f".{split}-", dir=folder.parent))
        try:
            self._write(split, tmp, clips, plan)
            try:
                os.rename(tmp, folder)
            except OSError:
                if not (folder / "index.json").is_file():
                    raise
                log.info("Split %r was generated concurrently; using %s", split, folder)
            else:
                log.info("Cached split %r in %s", split, folder)
        finally:
            if tmp.exists():
                shutil.rmtree(tmp, ignore_errors=True)

    # ------------------------------------------------------------------ loading

    def _load(self, split: str, folder: Path) -> dict[str, VideoDatasetPart]:
        try:
            index = json.loads((folder / "index.json").read_text())["sequences"]
            arrays = {p.stem: np.load(p, mmap_mode="r") for p in folder.glob("*.npy")}
        except (OSError, ValueError, KeyError) as err:
            raise ValueError(
                f"{folder}: unreadable video cache ({err}); delete the folder"
            ) from err
        missing = {"features", "kp2d", "bbox", "occluded", *_ARRAYS_3D} - set(arrays)
        if missing:
            raise ValueError(f"{folder}: video cache lacks {sorted(missing)}; delete the folder")
        parts: dict[str, list[VideoSequence]] = {name: [] for name in self.config.splits[split]}
        for entry in index:
            a, b = entry["start"], entry["stop"]
            spec = self.config.splits[split][entry["dataset"]]
            labels = {k: (arrays[k][a:b] if entry["has_3d"] else None) for k in _ARRAYS_3D}
            n = b - a
            parts[entry["dataset"]].append(
                VideoSequence(
                    name=entry["name"],
                    dataset=entry["dataset"],
                    subject=entry["subject"],
                    fps=self.config.fps,
                    features=arrays["features"][a:b],
                    kp2d=arrays["kp2d"][a:b],
                    bbox=arrays["bbox"][a:b],
                    occluded=arrays["occluded"][a:b],
                    valid=np.ones(n, dtype=bool),
                    w_smpl=np.full(n, spec.w_smpl, dtype=np.float32),
                    w_3d=np.full(n, spec.w_3d, dtype=np.float32),
                    **labels,
                )
            )
        return {
            name: VideoDatasetPart(
                name=name, sequences=seqs, stride=self.config.splits[split][name].stride
            )
            for name, seqs in parts.items()
        }


def synthetic_video(cfg: DictConfig) -> SyntheticVideo:
    """The benchmark of a composed root config: ``cfg.video`` filmed from ``cfg.motion``'s
    corpus with ``cfg.body``, cached under ``cfg.paths.cache_dir``."""
    cache_dir = Path(cfg.paths.cache_dir)

    def clips(split: str) -> list[MotionClip]:
        return load_corpus(cfg.motion, split, cache_dir)

    return SyntheticVideo(
        config=SyntheticVideoConfig.from_cfg(cfg.video),
        body=build_body_model(**plain(cfg.body)),
        clips_for_split=clips,
        cache_dir=cache_dir,
        motion_key=plain(cfg.motion),
        body_key=plain(cfg.body),
    )
