"""The configuration of the simulated video benchmark (``video=synthetic``, ``conf/video/``).

Frozen dataclasses validated on construction, each error naming its config key: the camera
ranges, noise levels and occlusion of a *flavour* (``wild``, ``studio``), the datasets of each
split, and the frozen backbone's size. :class:`SyntheticVideoConfig.from_cfg` builds them from
the ``video`` config group; :mod:`meva.video.synthetic` films the data they describe.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from omegaconf import DictConfig

from meva.plain_config import plain
from meva.video.backbone import FrozenBackbone
from meva.video.camera import CameraIntrinsics
from meva.video.dataset import NUM_KEYPOINTS

__all__ = [
    "CORRELATED_CHANNELS",
    "BackboneSpec",
    "CameraRanges",
    "CorrelatedNoise",
    "Flavour",
    "NoiseLevels",
    "OcclusionSpec",
    "SyntheticDatasetSpec",
    "SyntheticVideoConfig",
]


def _pair(value: Sequence[float], name: str) -> tuple[float, float]:
    lo, hi = (float(v) for v in value)
    if lo > hi:
        raise ValueError(f"{name}: expected [low, high] with low ≤ high, got {list(value)}")
    return lo, hi


@dataclass(frozen=True)
class CameraRanges:
    """Uniform ranges the camera of each sequence is drawn from (metres, degrees, deg/s)."""

    distance: tuple[float, float]
    height: tuple[float, float]
    heading_deg: tuple[float, float]
    pan_deg_per_s: tuple[float, float]
    follow: bool
    follow_seconds: float
    focal_px: float
    image_size: tuple[int, int]

    def __post_init__(self) -> None:
        for name in ("distance", "height", "heading_deg", "pan_deg_per_s"):
            object.__setattr__(self, name, _pair(getattr(self, name), f"camera.{name}"))
        if self.distance[0] <= 0:
            raise ValueError(f"camera.distance: expected positive metres, got {self.distance}")
        width, height = (int(v) for v in self.image_size)
        object.__setattr__(self, "image_size", (width, height))
        CameraIntrinsics(self.focal_px, width, height)  # validates


@dataclass(frozen=True)
class CorrelatedNoise:
    """The temporally correlated (AR(1)) part of one evidence channel's noise
    (:func:`meva.video.noise.correlated_noise`): per-element std ``amplitude`` (the channel's
    units; 0 = off, nothing drawn) and correlation time ``frames`` τ > 0 (lag-k autocorrelation
    exp(−k/τ))."""

    amplitude: float
    frames: float

    def __post_init__(self) -> None:
        for key in ("amplitude", "frames"):
            value = getattr(self, key)
            if isinstance(value, bool) or not isinstance(value, int | float):
                raise TypeError(f"{key}: expected a number, got {value!r}")
        if self.amplitude < 0:
            raise ValueError(f"amplitude: expected a std ≥ 0, got {self.amplitude}")
        if not self.frames > 0:
            raise ValueError(f"frames: expected a correlation time > 0 frames, got {self.frames}")


# The evidence channels that carry a correlated component, in the order they are drawn.
CORRELATED_CHANNELS = ("pose", "keypoints", "feature")


@dataclass(frozen=True)
class NoiseLevels:
    """Per-frame (white) Gaussian noise std: ``pose`` on the 6D pose evidence, ``keypoints`` on
    the crop-normalised keypoint evidence, ``feature`` added to the features, ``detector`` on the
    keypoint labels of 2D-only sequences; ``correlated`` maps each of ``pose``, ``keypoints``,
    ``feature`` to the AR(1) component added beside its white noise (:class:`CorrelatedNoise`)."""

    pose: float
    keypoints: float
    feature: float
    detector: float
    correlated: Mapping[str, CorrelatedNoise]

    def __post_init__(self) -> None:
        for name in ("pose", "keypoints", "feature", "detector"):
            if getattr(self, name) < 0:
                raise ValueError(f"noise.{name}: expected a std ≥ 0, got {getattr(self, name)}")
        given = dict(self.correlated)
        if set(given) != set(CORRELATED_CHANNELS):
            raise ValueError(
                f"noise.correlated: expected the keys {list(CORRELATED_CHANNELS)}, got "
                f"{sorted(given)}"
            )
        for channel, spec in given.items():
            if not isinstance(spec, CorrelatedNoise):
                spec = dict(spec)
                unknown = sorted(set(spec) - {"amplitude", "frames"})
                if unknown:
                    raise ValueError(
                        f"noise.correlated.{channel}: unknown key(s) {unknown}; expected "
                        "amplitude, frames"
                    )
                try:
                    spec = CorrelatedNoise(**spec)
                except (TypeError, ValueError) as err:  # name the full config key
                    raise type(err)(f"noise.correlated.{channel}.{err}") from err
            given[channel] = spec
        object.__setattr__(self, "correlated", {c: given[c] for c in CORRELATED_CHANNELS})


@dataclass(frozen=True)
class OcclusionSpec:
    """Occlusion segments: the fraction of frames occluded per sequence is drawn from ``rate``,
    each segment's length (frames) from ``segment_frames``; the corrupted evidence is
    ``(1 − strength)·true + strength·occluder``."""

    rate: tuple[float, float]
    segment_frames: tuple[int, int]
    strength: float

    def __post_init__(self) -> None:
        rate = _pair(self.rate, "occlusion.rate")
        if not (rate[0] >= 0.0 and rate[1] < 1.0):
            raise ValueError(f"occlusion.rate: expected fractions in [0, 1), got {list(rate)}")
        lo, hi = (int(v) for v in self.segment_frames)
        if not 1 <= lo <= hi:
            raise ValueError(f"occlusion.segment_frames: expected 1 ≤ low ≤ high, got {[lo, hi]}")
        if not 0.0 <= self.strength <= 1.0:
            raise ValueError(f"occlusion.strength: expected a value in [0, 1], got {self.strength}")
        object.__setattr__(self, "rate", rate)
        object.__setattr__(self, "segment_frames", (lo, hi))


@dataclass(frozen=True)
class Flavour:
    """How a family of videos is filmed and corrupted (``wild``, ``studio``, …)."""

    camera: CameraRanges
    noise: NoiseLevels
    occlusion: OcclusionSpec
    appearance_strength: float

    def at_feature_scale(self, factor: float) -> Flavour:
        """This flavour with the feature channel's noise (white and correlated) times ``factor``
        (the width scaling of :class:`SyntheticVideoConfig`); the other channels unchanged."""
        n = self.noise
        feature = n.correlated["feature"]
        correlated = {
            **n.correlated,
            "feature": CorrelatedNoise(feature.amplitude * factor, feature.frames),
        }
        noise = NoiseLevels(n.pose, n.keypoints, n.feature * factor, n.detector, correlated)
        return Flavour(self.camera, noise, self.occlusion, self.appearance_strength)

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> Flavour:
        d = dict(d)
        return cls(
            camera=CameraRanges(**d.pop("camera")),
            noise=NoiseLevels(**d.pop("noise")),
            occlusion=OcclusionSpec(**d.pop("occlusion")),
            **d,
        )


@dataclass(frozen=True)
class SyntheticDatasetSpec:
    """One simulated dataset of a split: ``sequences`` films of up to ``frames`` frames each.

    ``kind`` is ``3d`` (full labels) or ``2d`` (keypoints only); ``stride`` cuts its training
    windows; ``w_smpl``/``w_3d`` weight its SMPL and 3D losses (MEVA_REFERENCE §4.4).
    """

    flavour: str
    kind: str
    sequences: int
    frames: int
    stride: int
    w_smpl: float
    w_3d: float

    def __post_init__(self) -> None:
        if self.kind not in ("2d", "3d"):
            raise ValueError(f"kind: expected '2d' or '3d', got {self.kind!r}")
        if self.sequences < 1 or self.frames < 1 or self.stride < 1:
            raise ValueError(
                f"sequences/frames/stride: expected positive integers, got "
                f"{self.sequences}/{self.frames}/{self.stride}"
            )
        if self.kind == "2d" and (self.w_smpl or self.w_3d):
            raise ValueError("a 2d dataset has no SMPL or 3D labels: set w_smpl and w_3d to 0")


@dataclass(frozen=True)
class BackboneSpec:
    """The frozen backbone's size and seed (see :class:`~meva.video.backbone.FrozenBackbone`)."""

    seed: int
    hidden_dim: int
    num_layers: int
    appearance_dim: int
    keypoint_weight: float


@dataclass(frozen=True)
class SyntheticVideoConfig:
    """The whole ``video=synthetic`` config group (``conf/video/synthetic.yaml``).

    The feature noise of every flavour is given at ``noise_reference_dim`` features and scaled
    by √(``feature_dim`` / ``noise_reference_dim``) (:meth:`from_cfg`; ``flavours`` holds the
    scaled stds): a readout of D features averages per-feature noise over D, so the same
    signal-to-noise per output needs a std growing as √D — one setting serves D = 256 and the
    paper's 2048 (reports/benchmark_calibration.md).
    """

    seed: int
    fps: float
    feature_dim: int
    noise_reference_dim: int
    betas_std: float
    bbox_scale: float
    data_2d_ratio: float
    tail_window: bool
    backbone: BackboneSpec
    flavours: Mapping[str, Flavour]
    splits: Mapping[str, Mapping[str, SyntheticDatasetSpec]]

    @classmethod
    def from_cfg(cls, cfg: DictConfig | Mapping[str, Any]) -> SyntheticVideoConfig:
        """Build from the config group; unknown or missing keys raise TypeError."""
        d = dict(plain(cfg))
        d = dict(d)
        # What the models read (meva.video.sources): the benchmark films the same either way.
        d.pop("features", None)
        name = d.pop("name", "synthetic")
        if name != "synthetic":
            raise ValueError(f"video.name: expected 'synthetic', got {name!r}")
        reference = d.get("noise_reference_dim")
        if isinstance(reference, bool) or not isinstance(reference, int) or reference < 1:
            raise ValueError(
                f"video.noise_reference_dim: expected a feature width ≥ 1, got {reference!r}"
            )
        factor = math.sqrt(d.get("feature_dim", reference) / reference)
        flavours = {
            k: Flavour.from_dict(v).at_feature_scale(factor) for k, v in d.pop("flavours").items()
        }
        splits = {
            split: {ds: SyntheticDatasetSpec(**spec) for ds, spec in datasets.items()}
            for split, datasets in d.pop("splits").items()
        }
        for split, datasets in splits.items():
            for ds, spec in datasets.items():
                if spec.flavour not in flavours:
                    raise ValueError(
                        f"video.splits.{split}.{ds}.flavour: {spec.flavour!r} is not one of "
                        f"{sorted(flavours)}"
                    )
        return cls(
            backbone=BackboneSpec(**d.pop("backbone")), flavours=flavours, splits=splits, **d
        )

    def make_backbone(self) -> FrozenBackbone:
        """The frozen backbone every split of this config shares."""
        b = self.backbone
        return FrozenBackbone(
            feature_dim=self.feature_dim,
            num_keypoints=NUM_KEYPOINTS,
            appearance_dim=b.appearance_dim,
            hidden_dim=b.hidden_dim,
            num_layers=b.num_layers,
            keypoint_weight=b.keypoint_weight,
            appearance_strength=1.0,
            seed=b.seed,
        )
