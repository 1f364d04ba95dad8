"""Which video source a root config names: :func:`video_split`, the config-driven entry point.

It sits above the sources it dispatches to (the simulated benchmark, VIBE-format databases),
which build on :mod:`meva.video.dataset`'s schema, so nothing imports in a circle.
"""

from __future__ import annotations

from omegaconf import DictConfig

from meva.config_checks import check_video_config
from meva.geometry.body import build_body_model
from meva.plain_config import plain
from meva.video.dataset import VideoDatasetPart
from meva.video.keypoint_features import FEATURE_KINDS, keypoint_parts
from meva.video.synthetic import synthetic_video
from meva.video.threedpw import threedpw_split
from meva.video.vibe_db import vibe_split

__all__ = ["video_split"]


def video_split(cfg: DictConfig, split: str) -> dict[str, VideoDatasetPart]:
    """The datasets of ``split`` for a composed root config, by ``cfg.video.name``.

    ``synthetic`` films ``cfg.motion``'s corpus (generated once, cached under
    ``cfg.paths.cache_dir``); ``vibe_db`` reads the databases under ``cfg.video.db_dir``;
    ``threedpw`` 3DPW's sequence files and saved features under ``cfg.video.db_dir`` with
    ``cfg.body``; ``real_keypoints`` the keypoint training data for real video
    (:mod:`meva.video.real_keypoints`, with its own keypoint features). Misleading combinations
    are refused first (:func:`check_video_config`). With ``+video.features=keypoints`` every
    sequence's features are its 2D keypoints (:mod:`meva.video.keypoint_features`); the default,
    ``backbone``, keeps the image features.
    """
    check_video_config(cfg)
    name = cfg.video.name
    kind = cfg.video.get("features", "backbone")
    if kind not in FEATURE_KINDS:
        raise ValueError(f"video.features: expected one of {list(FEATURE_KINDS)}, got {kind!r}")
    if name == "real_keypoints":  # selected by config only: see staleness.CONFIG_SELECTED
        from meva.video.real_keypoints import real_keypoint_split

        return real_keypoint_split(cfg, split)
    if name == "synthetic":
        parts = synthetic_video(cfg).split(split)
    elif name == "vibe_db":
        parts = vibe_split(cfg.video, split)
    elif name == "threedpw":
        parts = threedpw_split(cfg.video, split, build_body_model(**plain(cfg.body)))
    else:
        raise ValueError(f"video.name: expected 'synthetic', 'real_keypoints', 'vibe_db' or "
                         f"'threedpw', got {name!r}")  # fmt: skip
    return keypoint_parts(parts, int(cfg.video.get("seed", 0))) if kind == "keypoints" else parts
