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
from meva.video.synthetic import synthetic_video
from meva.video.threedpw import threedpw_split
from meva.video.vibe_db import vibe_split

__all__ = ["video_split"]


def video_split(cfg: DictConfig, split: str) -> dict[str, VideoDatasetPart]:
    """The datasets of ``split`` for a composed root config, by ``cfg.video.name``.

    ``synthetic`` films ``cfg.motion``'s corpus (generated once, cached under
    ``cfg.paths.cache_dir``); ``vibe_db`` reads the databases under ``cfg.video.db_dir``;
    ``threedpw`` 3DPW's sequence files and saved features under ``cfg.video.db_dir`` with
    ``cfg.body``. Misleading combinations are refused first (:func:`check_video_config`).
    """
    check_video_config(cfg)
    name = cfg.video.name
    if name == "synthetic":
        return synthetic_video(cfg).split(split)
    if name == "vibe_db":
        return vibe_split(cfg.video, split)
    if name == "threedpw":
        return threedpw_split(cfg.video, split, build_body_model(**plain(cfg.body)))
    raise ValueError(f"video.name: expected 'synthetic', 'vibe_db' or 'threedpw', got {name!r}")
