"""Benchmark: loading mixed training batches of the simulated benchmark from its on-disk cache.

Target (issue 6): a batch of 32 windows × 90 frames at D = 2048 loads from the cache in under
20 ms. The batch goes through the real path — :func:`meva.video.dataset.mixed_training_set`
(19 2D + 13 3D windows, per-dataset strides) and a ``DataLoader`` with ``num_workers=0`` — from
the memory-mapped ``.npy`` cache, through :func:`~meva.video.dataset.mixed_training_loader`
(its numpy collate). Reported: the first batch after evicting the feature file from
the page cache (cold), the median and 90th percentile of warm batches, and the ratio to the same
batches built from features held in RAM (the reference, same run).

    python tests/benchmarks/bench_video_cache.py [--batches 50] [hydra overrides ...]
"""

from __future__ import annotations

import argparse
import dataclasses
import logging
import os
import sys
import time
from pathlib import Path

import numpy as np
from hydra import compose, initialize_config_dir
from machine_peak import log_not_gemm_work, measure_peaks

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "src"))

from meva.video.dataset import (  # noqa: E402
    VideoDatasetPart,
    mixed_training_loader,
    mixed_training_set,
)
from meva.video.synthetic import synthetic_video  # noqa: E402

TARGET_MS = 20.0
BATCH, SEQLEN, RATIO_2D = 32, 90, 0.6


def _evict(path: Path) -> None:
    """Drop one file's pages from the page cache (only that file; a cold read follows)."""
    fd = os.open(path, os.O_RDONLY)
    try:
        os.posix_fadvise(fd, 0, 0, os.POSIX_FADV_DONTNEED)
    finally:
        os.close(fd)


def _time_batches(parts: list[VideoDatasetPart], batches: int) -> tuple[float, list[float]]:
    loader = mixed_training_loader(
        mixed_training_set(parts, SEQLEN, BATCH, RATIO_2D, batches + 1, seed=0)
    )
    times, it = [], iter(loader)
    for _ in range(batches + 1):
        start = time.perf_counter()
        batch = next(it)
        times.append((time.perf_counter() - start) * 1000)
    assert batch["features"].shape == (BATCH, SEQLEN, parts[0].sequences[0].feature_dim)
    return times[0], times[1:]


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--batches", type=int, default=50)
    parser.add_argument("overrides", nargs="*", help="Hydra overrides")
    args = parser.parse_args()
    logging.basicConfig(level=logging.INFO, format="%(name)s: %(message)s")
    log_not_gemm_work("loading cached batches", measure_peaks())
    with initialize_config_dir(config_dir=str(ROOT / "conf"), version_base=None):
        cfg = compose(
            "config",
            overrides=[f"paths.root_dir={ROOT}", "video.feature_dim=2048", *args.overrides],
        )
    video = synthetic_video(cfg)
    start = time.perf_counter()
    parts = list(video.split("train").values())
    print(
        f"train split ready in {time.perf_counter() - start:.1f} s "
        f"({sum(p.num_frames for p in parts)} frames, D={cfg.video.feature_dim}) "
        f"at {video.split_dir('train')}"
    )
    _evict(video.split_dir("train") / "features.npy")
    cold, warm = _time_batches(parts, args.batches)
    in_ram = [
        dataclasses.replace(
            p,
            sequences=[dataclasses.replace(s, features=np.array(s.features)) for s in p.sequences],
        )
        for p in parts
    ]
    _, reference = _time_batches(in_ram, args.batches)
    median, p90 = np.median(warm), np.percentile(warm, 90)
    ref = np.median(reference)
    print(
        f"batch {BATCH}×{SEQLEN}×{cfg.video.feature_dim} from the cache: cold {cold:.1f} ms, "
        f"warm median {median:.1f} ms (p90 {p90:.1f}); in-RAM reference {ref:.1f} ms; "
        f"ratio cache/RAM {median / ref:.2f}"
    )
    ok = median < TARGET_MS
    print(f"target < {TARGET_MS:.0f} ms (warm median): {'PASS' if ok else 'FAIL'}")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
