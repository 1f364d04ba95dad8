"""The ``stage=body`` job: build the configured body, pose it with random poses, report on it.

``body_demo(cfg)`` builds the body from ``cfg.body`` (``source: builtin | file``,
``model_path``, ``h36m_regressor_path``), samples ``cfg.body_demo.frames`` human-like poses
with ``cfg.body_demo.seed`` (:func:`random_human_poses`), poses them (joints for every frame,
the full mesh for the first :data:`SKINNED_FRAMES`), and logs and returns: standing height, rest
bone lengths and their largest change over all posed frames (which must be ~0: FK is rigid),
per-joint position ranges in the pelvis frame, and the time each path took.
"""

from __future__ import annotations

import logging
import time

import numpy as np
import torch
from omegaconf import DictConfig
from scipy.spatial.transform import Rotation
from tqdm import tqdm

from meva.geometry.body import BodyModel, build_body_model
from meva.geometry.joints import SMPL24_NAMES, SMPL_PARENTS
from meva.geometry.rotations import aa_to_rotmat
from meva.plain_config import plain

log = logging.getLogger(__name__)

SKINNED_FRAMES = 256  # frames whose full mesh is skinned (the joints path covers all frames)
CHUNK_FRAMES = 10_000  # frames posed per call, bounding memory for long runs
WARMUP_FRAMES = 64  # posed once before timing, so the times exclude first-call set-up

# Joint rotation ranges (degrees) about the rest-pose x (left), y (up), z (forward) axes, as
# extrinsic x-then-y-then-z angles, for the centre and left joints. In the T-pose: negative x
# at a hip swings the thigh forward, positive x at a knee bends it; negative z at the left
# shoulder lowers the arm, negative y swings it forward, negative y at the left elbow bends it.
# The right side is the mirror image (y and z ranges negated).
_JOINT_RANGES_DEG: dict[str, tuple[tuple[float, float], ...]] = {
    "pelvis": ((-15, 15), (-180, 180), (-10, 10)),
    "l_hip": ((-90, 20), (-30, 30), (-10, 40)),
    "spine1": ((-10, 25), (-15, 15), (-10, 10)),
    "l_knee": ((0, 130), (-3, 3), (-3, 3)),
    "spine2": ((-10, 20), (-15, 15), (-10, 10)),
    "l_ankle": ((-30, 30), (-10, 10), (-15, 15)),
    "spine3": ((-10, 20), (-15, 15), (-10, 10)),
    "l_foot": ((-20, 30), (-5, 5), (-5, 5)),
    "neck": ((-20, 30), (-30, 30), (-15, 15)),
    "l_collar": ((-5, 5), (-10, 10), (-5, 15)),
    "head": ((-20, 20), (-30, 30), (-15, 15)),
    "l_shoulder": ((-40, 40), (-60, 40), (-80, 40)),
    "l_elbow": ((-5, 5), (-140, 0), (-5, 5)),
    "l_wrist": ((-30, 30), (-20, 20), (-40, 40)),
    "l_hand": ((-15, 15), (-15, 15), (-15, 15)),
}


def _joint_ranges_rad() -> np.ndarray:
    """(24, 3, 2) low/high angles in radians for every joint (right side mirrored)."""
    ranges = np.zeros((len(SMPL24_NAMES), 3, 2))
    for j, name in enumerate(SMPL24_NAMES):
        if name.startswith("r_"):
            left = np.asarray(_JOINT_RANGES_DEG["l_" + name[2:]], dtype=float)
            ranges[j, 0] = left[0]
            ranges[j, 1:] = -left[1:, ::-1]
        else:
            ranges[j] = _JOINT_RANGES_DEG[name]
    return np.radians(ranges)


def random_human_poses(frames: int, seed: int) -> torch.Tensor:
    """``frames`` random, anatomically bounded SMPL poses (frames, 24, 3) axis-angle, float32.

    Each joint's extrinsic x, y, z angles are drawn uniformly from its range (see
    ``_JOINT_RANGES_DEG``); the root gets any heading. Deterministic for a given ``seed``.
    """
    if frames < 1:
        raise ValueError(f"frames: expected a positive number of frames, got {frames}")
    ranges = _joint_ranges_rad()
    rng = np.random.default_rng(seed)
    angles = rng.uniform(ranges[..., 0], ranges[..., 1], size=(frames, *ranges.shape[:2]))
    rotvec = Rotation.from_euler("xyz", angles.reshape(-1, 3)).as_rotvec()
    return torch.as_tensor(rotvec.reshape(frames, len(SMPL24_NAMES), 3), dtype=torch.float32)


def _timed_joints(body: BodyModel, poses: torch.Tensor) -> tuple[torch.Tensor, float, float]:
    """SMPL-24 and common-14 joints of all ``poses`` in chunks; their wall times in seconds."""
    chunks = list(torch.split(poses, CHUNK_FRAMES))
    body.joints(chunks[0][:WARMUP_FRAMES]), body.common14(chunks[0][:WARMUP_FRAMES])  # warm-up
    joints, seconds, seconds14 = [], 0.0, 0.0
    for chunk in tqdm(chunks, desc="posing joints", disable=len(chunks) < 2):
        start = time.perf_counter()
        joints.append(body.joints(chunk))
        seconds += time.perf_counter() - start
        start = time.perf_counter()
        body.common14(chunk)
        seconds14 += time.perf_counter() - start
    return torch.cat(joints), seconds, seconds14


def _bone_lengths(joints: torch.Tensor) -> torch.Tensor:
    """Lengths (..., 23) of the bones joint → parent for joints 1..23."""
    child = list(range(1, len(SMPL_PARENTS)))
    parent = [SMPL_PARENTS[j] for j in child]
    return (joints[..., child, :] - joints[..., parent, :]).norm(dim=-1)


def _log_joint_ranges(rest_bones: torch.Tensor, low: torch.Tensor, high: torch.Tensor) -> None:
    """One line per joint: its bone length and its min / max position in the pelvis frame."""
    log.info("Joint positions in the pelvis frame over all frames (x left, y up, z forward):")
    log.info("%-11s %7s   %-26s %-26s", "joint", "bone m", "min x y z (m)", "max x y z (m)")
    for j, name in enumerate(SMPL24_NAMES):
        bone = f"{float(rest_bones[j - 1]):.3f}" if j else "-"
        lo = " ".join(f"{v:+.3f}" for v in low[j].tolist())
        hi = " ".join(f"{v:+.3f}" for v in high[j].tolist())
        log.info("%-11s %7s   %-26s %-26s", name, bone, lo, hi)


def body_demo(cfg: DictConfig) -> dict:
    """Build ``cfg.body``, pose ``cfg.body_demo.frames`` random poses, log and return statistics."""
    body = build_body_model(**plain(cfg.body))
    frames, seed = int(cfg.body_demo.frames), int(cfg.body_demo.seed)
    log.info("Body model %s <cfg.body.source=%s>", body.extra_repr(), cfg.body.source)
    poses = random_human_poses(frames, seed)
    with torch.no_grad():
        height = float(body.height())
        rest = body.rest_joints()
        joints, joints_s, common14_s = _timed_joints(body, poses)
        skinned = poses[:SKINNED_FRAMES]
        body(skinned[:1])  # warm-up
        start = time.perf_counter()
        vertices = body(skinned).vertices
        vertices_s = time.perf_counter() - start
    rest_bones = _bone_lengths(rest)
    deviation = float((_bone_lengths(joints) - rest_bones).abs().max())
    # Ranges in the pelvis frame (root rotation undone), so they show the limbs' reach.
    root_rot = aa_to_rotmat(poses[:, 0])
    in_root = (joints - joints[:, :1]) @ root_rot  # row vectors: (R^T p)^T = p^T R
    low, high = in_root.amin(dim=0), in_root.amax(dim=0)
    lowest_vertex = float(vertices[..., 1].amin())
    log.info("Posed %d frames <cfg.body_demo.frames=%d, seed=%d>", frames, frames, seed)
    log.info("Standing height (head top to sole, beta=0): %.3f m", height)
    log.info(
        "Joints: %.3f s (%.0f frames/s); common-14: %.3f s; mesh of %d frames: %.3f s",
        joints_s, frames / joints_s, common14_s, len(skinned), vertices_s,
    )  # fmt: skip
    log.info(
        "Bone lengths invariant to pose: max |posed - rest| = %.2e m over %d frames",
        deviation, frames,
    )  # fmt: skip
    _log_joint_ranges(rest_bones, low, high)
    log.info("Lowest mesh point over the skinned frames: %.3f m (pelvis at 0)", lowest_vertex)
    return {
        "source": body.source,
        "frames": frames,
        "seed": seed,
        "height_m": height,
        "bone_lengths_m": {SMPL24_NAMES[j]: float(rest_bones[j - 1]) for j in range(1, 24)},
        "bone_length_max_deviation_m": deviation,
        "joint_ranges_m": {
            name: {"min": low[j].tolist(), "max": high[j].tolist()}
            for j, name in enumerate(SMPL24_NAMES)
        },
        "joints_seconds": joints_s,
        "joints_frames_per_second": frames / joints_s,
        "common14_seconds": common14_s,
        "skinned_frames": len(skinned),
        "skinning_seconds": vertices_s,
        "lowest_vertex_m": lowest_vertex,
    }
