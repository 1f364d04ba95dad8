"""Benchmark: convert the shipped BVH clips to SMPL-24 at 30 fps, then reload them cached.

Two measurements, each repeated (a fresh temporary cache per repeat; best and median reported):

- ``cmu``: the 23 CMU clips one after the other with ``load_bvh`` (issue 4: cold < 20 s, a
  cached reload < 1 s);
- ``mocap``: every clip of ``motion=mocap`` — all 874 Bandai-Namco and all 23 CMU clips, its
  train, val and test splits — through ``meva.motion.corpus`` with ``--workers`` conversion
  processes (issue 14: cold ≤ 60 s on 2 cores, a warm reload ≤ 3 s), and the memory the
  training split's clips take (≤ 300 MB), with the process's peak resident size beside it.

    python tests/benchmarks/bench_bvh.py [--data ../shared/data] [--repeats 3] [--workers 2]

The built-in body (the retargeting target) is built once, outside the timings, as
:func:`meva.motion.corpus.load_corpus` does.
"""

from __future__ import annotations

import argparse
import logging
import os
import resource
import statistics
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "src"))

from meva.motion.corpus import load_corpus, load_parts  # noqa: E402
from meva.motion.retarget import builtin_target, load_bvh  # noqa: E402

log = logging.getLogger("bench_bvh")


def _convert_all(files: list[Path], cache: Path) -> tuple[float, list]:
    target = builtin_target()
    start = time.perf_counter()
    clips = [load_bvh(f, cache_dir=cache, target=target) for f in files]
    return time.perf_counter() - start, clips


def _mocap_config(data: Path, workers: int) -> dict:
    from hydra import compose, initialize_config_dir

    from meva.plain_config import plain

    with initialize_config_dir(str(ROOT / "conf"), version_base="1.3"):
        cfg = compose("config", overrides=["motion=mocap", f"paths.data_dir={data.resolve()}"])
    motion = plain(cfg.motion)
    for part in motion["corpora"].values():
        part["corpus"]["workers"] = workers
    return motion


def _load_mocap(motion: dict, cache: Path) -> tuple[float, list, list]:
    """(seconds, the training split's clips, every clip of the three splits)."""
    start = time.perf_counter()
    train = [c for part in load_parts(motion, "train", cache) for c in part.clips]
    held_out = load_corpus(motion, "val", cache) + load_corpus(motion, "test", cache)
    return time.perf_counter() - start, train, train + held_out


def _bench_cmu(data: Path, repeats: int) -> None:
    files = sorted((data / "cmu_mocap").rglob("*.bvh"))
    if not files:
        raise SystemExit(f"no BVH files under {data / 'cmu_mocap'}")
    cold, warm = [], []
    for _ in range(repeats):
        with tempfile.TemporaryDirectory() as tmp:
            seconds, clips = _convert_all(files, Path(tmp))
            cold.append(seconds)
            seconds, again = _convert_all(files, Path(tmp))
            warm.append(seconds)
            if not all(np.array_equal(a.poses, b.poses) for a, b in zip(clips, again, strict=True)):
                raise SystemExit("cached clips differ from the converted ones")
    log.info("CMU BVH clips: %d files, %.1f MB, %d frames at 30 fps; %d CPU cores visible",
             len(files), sum(f.stat().st_size for f in files) / 1e6,
             sum(c.num_frames for c in clips), os.cpu_count())  # fmt: skip
    log.info("  convert (cold cache, serial): best %.2f s, median %.2f s  (target < 20 s)",
             min(cold), statistics.median(cold))  # fmt: skip
    log.info("  reload (warm cache):          best %.3f s, median %.3f s  (target < 1 s)",
             min(warm), statistics.median(warm))  # fmt: skip


def _bench_mocap(data: Path, repeats: int, workers: int) -> None:
    motion = _mocap_config(data, workers)
    cold, warm = [], []
    for _ in range(repeats):
        with tempfile.TemporaryDirectory() as tmp:
            seconds, _, clips = _load_mocap(motion, Path(tmp))
            cold.append(seconds)
            seconds, train, again = _load_mocap(motion, Path(tmp))
            warm.append(seconds)
            if not all(np.array_equal(a.poses, b.poses) for a, b in zip(clips, again, strict=True)):
                raise SystemExit("cached clips differ from the converted ones")
    train_bytes = sum(c.poses.nbytes + c.trans.nbytes for c in train)
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024  # KiB on Linux
    log.info("motion=mocap: %d clips (train %d: %d frames, %.1f min), %d conversion workers",
             len(again), len(train), sum(c.num_frames for c in train),
             sum(c.duration for c in train) / 60, workers)  # fmt: skip
    log.info("  convert (cold cache): best %.1f s, median %.1f s  (target <= 60 s)",
             min(cold), statistics.median(cold))  # fmt: skip
    log.info("  reload (warm cache):  best %.2f s, median %.2f s  (target <= 3 s)",
             min(warm), statistics.median(warm))  # fmt: skip
    log.info("  training corpus in memory: %.1f MB of clip arrays (target <= 300 MB); peak "
             "resident size of this process %.0f MB", train_bytes / 2**20, peak)  # fmt: skip


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data", type=Path, default=ROOT / ".." / "shared" / "data")
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--only", choices=("cmu", "mocap"), default=None)
    args = parser.parse_args()
    logging.basicConfig(level=logging.WARNING, format="%(message)s")
    log.setLevel(logging.INFO)
    if args.only in (None, "cmu"):
        _bench_cmu(args.data, args.repeats)
    if args.only in (None, "mocap"):
        _bench_mocap(args.data, args.repeats, args.workers)


if __name__ == "__main__":
    main()
