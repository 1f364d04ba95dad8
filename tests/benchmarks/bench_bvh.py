"""Benchmark: convert the shipped CMU BVH clips to SMPL-24 at 30 fps, then reload them cached.

Targets (issue 4): converting the 23 clips < 20 s on 2 cores; a cached reload < 1 s.

    python tests/benchmarks/bench_bvh.py [--data ../shared/data] [--repeats 3]

Each repeat converts into a fresh temporary cache (cold) and then reloads from it (warm); the
best and the median of the repeats are reported. The built-in body (the retargeting target) is
built once, outside the timings, as :func:`meva.motion.corpus.load_corpus` does.
"""

from __future__ import annotations

import argparse
import logging
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "src"))

from meva.motion.retarget import builtin_target, load_bvh  # noqa: E402

log = logging.getLogger("bench_bvh")


def _convert_all(files: list[Path], cache: Path) -> tuple[float, list]:
    target = builtin_target()
    start = time.perf_counter()
    clips = [load_bvh(f, cache_dir=cache, target=target) for f in files]
    return time.perf_counter() - start, clips


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data", type=Path, default=ROOT / ".." / "shared" / "data")
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    logging.basicConfig(level=logging.INFO, format="%(message)s")
    files = sorted((args.data / "cmu_mocap").rglob("*.bvh"))
    if not files:
        raise SystemExit(f"no BVH files under {args.data / 'cmu_mocap'}")
    cold, warm = [], []
    for _ in range(args.repeats):
        with tempfile.TemporaryDirectory() as tmp:
            seconds, clips = _convert_all(files, Path(tmp))
            cold.append(seconds)
            seconds, again = _convert_all(files, Path(tmp))
            warm.append(seconds)
            if not all(np.array_equal(a.poses, b.poses) for a, b in zip(clips, again, strict=True)):
                raise SystemExit("cached clips differ from the converted ones")
    frames = sum(c.num_frames for c in clips)
    log.info(
        "CMU BVH clips: %d files, %.1f MB, %d frames at 30 fps; %d CPU cores visible",
        len(files),
        sum(f.stat().st_size for f in files) / 1e6,
        frames,
        os.cpu_count(),
    )
    log.info(
        "convert (cold cache): best %.2f s, median %.2f s  (target < 20 s)",
        min(cold),
        statistics.median(cold),
    )
    log.info(
        "reload (warm cache):  best %.3f s, median %.3f s  (target < 1 s)",
        min(warm),
        statistics.median(warm),
    )


if __name__ == "__main__":
    main()
