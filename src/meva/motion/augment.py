"""The motion VAE's augmentations (MEVA §2): speed (FR), mirror (LR), random root (RR), reversal.

Each is a pure function of a :class:`~meva.motion.clip.MotionClip` (a new clip is returned, the
input is never modified), seeded through an explicit ``numpy.random.Generator``:

- :func:`change_rate` — FR. ``method="stride"`` is the original script: ``poses[::int(fps /
  rate)]`` (integer strides only, never more frames than the source; a rate above the source's
  raises). ``method="interpolate"`` is the paper's up/down-sampling: slerp on rotations,
  linear on translation (:mod:`meva.motion.resample`). The result carries its true ``fps``;
  the VAE reads its frames as if at 30 fps, which is what makes it a speed change.
- :func:`mirror` — LR: joint permutation + axis-angle (x, y, z) → (x, −y, −z) for every joint,
  root included (:func:`meva.geometry.mirror.mirror_aa`), a mirror through the x = 0 plane.
  The translation is mirrored too (x → −x) unless ``mirror_trans=False`` (the original keeps
  the unmirrored ``trans``).
- :func:`random_root` — RR: ``R_t' = R_target · R_0⁻¹ · R_t`` for the root of every frame, so
  frame 0's root becomes ``R_target`` and every frame keeps its root relative to frame 0.
  ``mode="hemisphere"`` is the original's draw, yaw ~ U[0, 2π), pitch ~ U[π, 4π/3),
  ``R_target = Rx(pitch) · Ry(yaw)``; ``mode="sphere"`` draws ``R_target`` uniformly over all
  rotations (the paper's "unit sphere": a uniform up direction and a uniform heading about it).
  Body joints and, as in the original, ``trans`` are kept; ``rotate_trans=True`` turns the
  trajectory with the root about the frame-0 pelvis.
- :func:`time_reverse` — frames in reverse order (the original applies it per window in the
  loader, see :class:`meva.motion.windows.MotionWindows`).

:func:`augment_corpus` expands a corpus as the original script does: for every clip, the
original and (LR) its mirror, each at every FR rate (duplicate strides dropped), each with
``root_draws`` random roots (RR), i.e. up to 2 × 3 × 3 = 18 clips per clip.
"""

from __future__ import annotations

import dataclasses
import logging
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Literal

import numpy as np
from scipy.spatial.transform import Rotation
from tqdm import tqdm

from meva.geometry.mirror import mirror_aa, mirror_translation
from meva.motion.clip import MotionClip
from meva.motion.resample import resample_clip
from meva.plain_config import plain

log = logging.getLogger(__name__)

__all__ = [
    "AugmentConfig",
    "augment_corpus",
    "change_rate",
    "mirror",
    "random_root",
    "sample_root_rotation",
    "time_reverse",
]

RateMethod = Literal["stride", "interpolate"]
RootMode = Literal["hemisphere", "sphere"]
HEMISPHERE_PITCH = (np.pi, 4.0 * np.pi / 3.0)  # the original's pitch range about x, radians


def _rename(clip: MotionClip, tag: str, **changes: object) -> MotionClip:
    return dataclasses.replace(clip, name=f"{clip.name}+{tag}", **changes)


def change_rate(clip: MotionClip, rate: float, method: RateMethod = "interpolate") -> MotionClip:
    """FR: ``clip`` sampled at ``rate`` fps, by integer stride or by interpolation."""
    if not rate > 0:
        raise ValueError(f"rate: expected a positive frame rate, got {rate}")
    if method == "interpolate":
        out = resample_clip(clip, rate)
        return _rename(out, f"fr{rate:g}")
    if method == "stride":
        stride = int(clip.fps / rate)
        if stride < 1:
            raise ValueError(
                f"clip {clip.name}: stride subsampling cannot raise {clip.fps:g} fps "
                f"to {rate:g} fps (stride int({clip.fps:g}/{rate:g}) = 0); load the "
                "corpus at its mocap rate (motion.fps=null) or use "
                "augment.rate_method=interpolate"
            )
        return _rename(
            clip,
            f"s{stride}",
            poses=clip.poses[::stride],
            trans=clip.trans[::stride],
            fps=clip.fps / stride,
        )
    raise ValueError(f"method: expected 'stride' or 'interpolate', got {method!r}")


def mirror(clip: MotionClip, mirror_trans: bool = True) -> MotionClip:
    """LR: the left/right mirror image of ``clip`` (through the x = 0 plane)."""
    trans = mirror_translation(clip.trans) if mirror_trans else clip.trans.copy()
    return _rename(clip, "lr", poses=mirror_aa(clip.poses), trans=trans)


def sample_root_rotation(rng: np.random.Generator, mode: RootMode = "hemisphere") -> np.ndarray:
    """A target root orientation (3, 3) for RR (see the module docstring)."""
    if mode == "hemisphere":
        yaw = rng.uniform(0.0, 2.0 * np.pi)
        pitch = rng.uniform(*HEMISPHERE_PITCH)
        return Rotation.from_euler("XY", [pitch, yaw]).as_matrix()  # intrinsic: Rx(pitch) @ Ry(yaw)
    if mode == "sphere":
        # A normalised 4-D Gaussian is a uniform unit quaternion: a uniform (Haar) rotation.
        quat_xyzw = rng.standard_normal(4)
        return Rotation.from_quat(quat_xyzw / np.linalg.norm(quat_xyzw)).as_matrix()
    raise ValueError(f"mode: expected 'hemisphere' or 'sphere', got {mode!r}")


def random_root(
    clip: MotionClip,
    rng: np.random.Generator | None = None,
    mode: RootMode = "hemisphere",
    target: np.ndarray | None = None,
    rotate_trans: bool = False,
) -> MotionClip:
    """RR: frame 0's root becomes ``target`` (default: drawn with ``rng``), relative motion kept."""
    if target is None:
        if rng is None:
            raise ValueError("random_root: pass a numpy Generator (rng) or a target rotation")
        target = sample_root_rotation(rng, mode)
    target = np.asarray(target, dtype=np.float64)
    if target.shape != (3, 3):
        raise ValueError(f"target: expected a (3, 3) rotation matrix, got {target.shape}")
    root = Rotation.from_rotvec(clip.poses[:, 0].astype(np.float64))
    change = Rotation.from_matrix(target) * root[0].inv()  # R_target · R_0⁻¹
    poses = clip.poses.copy()
    poses[:, 0] = (change * root).as_rotvec()
    trans = clip.trans.copy()
    if rotate_trans:
        trans = trans[0] + change.apply(clip.trans - clip.trans[0])
    return _rename(clip, "rr", poses=poses, trans=trans)


def time_reverse(clip: MotionClip) -> MotionClip:
    """The clip played backwards."""
    return _rename(clip, "rev", poses=clip.poses[::-1].copy(), trans=clip.trans[::-1].copy())


@dataclass(frozen=True)
class AugmentConfig:
    """The ``augment`` config group: which augmentations run, and how.

    ``rates`` (FR; None or empty = the clips' own rate), ``rate_method`` ("interpolate" or
    "stride"), ``mirror`` (LR) and ``mirror_trans``, ``root_draws`` (RR: random roots per
    variant; 0 = off) with ``root_mode`` and ``rotate_trans``, and ``time_reverse_prob`` (per
    training window, used by :class:`meva.motion.windows.MotionWindows`), and
    ``joint_offset_deg`` (a lever, 0 = off: the std in degrees of a random constant rotation
    offset per body joint and training window, also applied by the sampler). ``name`` is the
    preset's name.
    """

    name: str = "custom"
    rates: Sequence[float] | None = None
    rate_method: RateMethod = "interpolate"
    mirror: bool = False
    mirror_trans: bool = True
    root_draws: int = 0
    root_mode: RootMode = "hemisphere"
    rotate_trans: bool = False
    time_reverse_prob: float = 0.0
    joint_offset_deg: float = 0.0

    def __post_init__(self) -> None:
        rates = tuple(float(r) for r in self.rates) if self.rates else ()
        if any(not r > 0 for r in rates):
            raise ValueError(f"augment.rates: expected positive frame rates, got {list(rates)}")
        object.__setattr__(self, "rates", rates)
        if self.rate_method not in ("stride", "interpolate"):
            raise ValueError(
                f"augment.rate_method: expected 'stride' or 'interpolate', got {self.rate_method!r}"
            )
        if self.root_mode not in ("hemisphere", "sphere"):
            raise ValueError(
                f"augment.root_mode: expected 'hemisphere' or 'sphere', got {self.root_mode!r}"
            )
        if self.root_draws < 0:
            raise ValueError(f"augment.root_draws: expected >= 0, got {self.root_draws}")
        if not 0.0 <= self.time_reverse_prob <= 1.0:
            raise ValueError(
                f"augment.time_reverse_prob: expected a probability, got {self.time_reverse_prob}"
            )
        if not 0.0 <= self.joint_offset_deg <= 180.0:
            raise ValueError(
                f"augment.joint_offset_deg: expected 0-180 degrees, got {self.joint_offset_deg}"
            )

    @classmethod
    def from_cfg(cls, cfg: object) -> AugmentConfig:
        """Build from a config mapping (e.g. ``cfg.augment``); unknown keys raise a TypeError."""
        values = plain(cfg)
        if not isinstance(values, dict):
            raise TypeError(f"augment config: expected a mapping, got {type(cfg).__name__}")
        return cls(**values)


def _rate_variants(clip: MotionClip, cfg: AugmentConfig) -> list[MotionClip]:
    if not cfg.rates:
        return [clip]
    if cfg.rate_method == "stride":
        # The original keeps the unique strides: 120 fps → strides 6, 4, 3 for 20/30/40 fps.
        strides: dict[int, float] = {}
        for rate in cfg.rates:
            strides.setdefault(int(clip.fps / rate), rate)
        return [change_rate(clip, rate, "stride") for rate in strides.values()]
    return [change_rate(clip, rate, "interpolate") for rate in cfg.rates]


def augment_corpus(
    clips: Sequence[MotionClip], cfg: AugmentConfig, seed: int = 0
) -> list[MotionClip]:
    """Expand ``clips`` as the original script does (mirror → rates → root draws).

    Deterministic for ``seed``; each clip draws from its own stream, so the result for one clip
    does not depend on the others. Time reversal is not applied here (see the sampler).
    """
    out: list[MotionClip] = []
    for i, clip in enumerate(tqdm(clips, desc="augment", unit="clip", disable=len(clips) < 50)):
        rng = np.random.default_rng([seed, i])
        flips = [clip, mirror(clip, cfg.mirror_trans)] if cfg.mirror else [clip]
        for variant in flips:
            for rated in _rate_variants(variant, cfg):
                if cfg.root_draws == 0:
                    out.append(rated)
                for _ in range(cfg.root_draws):
                    out.append(
                        random_root(rated, rng, cfg.root_mode, rotate_trans=cfg.rotate_trans)
                    )
    log.info("Augmentation <augment=%s>: %d clips → %d", cfg.name, len(clips), len(out))
    return out
