"""Content hashes of the generated data: the synthetic motion corpus and the simulated benchmark.

``python tests/data_hashes.py [OVERRIDE ...]`` composes the root config with the Hydra overrides
given (e.g. ``experiment=ci``), generates every split of the motion corpus and of the video
benchmark into a temporary cache, and prints one SHA-256 per split as JSON. The hashes cover the
data's bytes (every array, the sequence index), not the cache key, so a refactoring that renames
config keys still compares equal when it leaves the data alone. ``test_data_hashes.py`` holds
the CI-size hashes; the quickstart's are recorded in docs/synthetic.md.
"""

from __future__ import annotations

import hashlib
import json
import logging
import sys
import tempfile
from pathlib import Path

import numpy as np
from hydra import compose, initialize_config_dir
from omegaconf import DictConfig

from meva.motion.corpus import SPLITS, load_corpus
from meva.video.synthetic import synthetic_video

CONF = Path(__file__).resolve().parents[1] / "conf"


def _update(digest: hashlib._Hash, array: np.ndarray) -> None:
    array = np.ascontiguousarray(array)
    digest.update(f"{array.dtype.str}{array.shape}".encode())
    digest.update(array.tobytes())


def motion_hash(cfg: DictConfig, split: str, cache_dir: Path) -> str:
    """SHA-256 over every clip of ``split``: names, subjects, fps, poses, trans and betas."""
    digest = hashlib.sha256()
    for clip in load_corpus(cfg.motion, split, cache_dir):
        digest.update(f"{clip.source}/{clip.subject}/{clip.name}@{clip.fps}".encode())
        _update(digest, clip.poses)
        _update(digest, clip.trans)
        if clip.betas is not None:
            _update(digest, np.asarray(clip.betas))
    return digest.hexdigest()


def video_hash(cfg: DictConfig, split: str) -> str:
    """SHA-256 over the cached arrays (sorted by name) and ``index.json`` of a benchmark split."""
    video = synthetic_video(cfg)
    video.split(split)
    folder = video.split_dir(split)
    digest = hashlib.sha256()
    digest.update((folder / "index.json").read_bytes())
    for path in sorted(folder.glob("*.npy")):
        digest.update(path.name.encode())
        _update(digest, np.load(path))
    return digest.hexdigest()


def data_hashes(overrides: list[str], root: Path) -> dict[str, str]:
    """``{"motion/<split>": sha, "video/<split>": sha}`` for the config ``overrides`` compose."""
    with initialize_config_dir(str(CONF), version_base="1.3"):
        cfg = compose("config", overrides=[*overrides, f"paths.root_dir={root}"])
    cache_dir = Path(cfg.paths.cache_dir)
    hashes = {f"motion/{s}": motion_hash(cfg, s, cache_dir) for s in SPLITS}
    hashes.update({f"video/{s}": video_hash(cfg, s) for s in SPLITS})
    return hashes


def main(argv: list[str]) -> None:
    logging.basicConfig(level=logging.WARNING)
    with tempfile.TemporaryDirectory() as tmp:
        sys.stdout.write(json.dumps({"overrides": argv, **data_hashes(argv, Path(tmp))}, indent=1))
        sys.stdout.write("\n")


if __name__ == "__main__":
    main(sys.argv[1:])
