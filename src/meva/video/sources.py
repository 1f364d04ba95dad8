"""Which video source a root config names: :func:`video_split`, the config-driven entry point.

It sits above the sources it dispatches to (the simulated benchmark, VIBE-format databases),
which build on :mod:`meva.video.dataset`'s schema, so nothing imports in a circle.
"""

from __future__ import annotations

from omegaconf import DictConfig

from meva.video.dataset import VideoDatasetPart
from meva.video.synthetic import synthetic_video
from meva.video.vibe_db import vibe_split

__all__ = ["video_split"]


def video_split(cfg: DictConfig, split: str) -> dict[str, VideoDatasetPart]:
    """The datasets of ``split`` for a composed root config, by ``cfg.video.name``.

    ``synthetic`` films ``cfg.motion``'s corpus (generated once, cached under
    ``cfg.paths.cache_dir``); ``vibe_db`` reads the databases under ``cfg.video.db_dir``.
    """
    name = cfg.video.name
    if name == "synthetic":
        return synthetic_video(cfg).split(split)
    if name == "vibe_db":
        return vibe_split(cfg.video, split)
    raise ValueError(f"video.name: expected 'synthetic' or 'vibe_db', got {name!r}")
