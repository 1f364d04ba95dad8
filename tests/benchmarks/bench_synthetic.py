"""Benchmark: generating the synthetic motion corpus (target: 60 clips × 10 s in a few seconds).

Run: ``python tests/benchmarks/bench_synthetic.py [--clips 60] [--seconds 10]``. Reports the
wall time of :func:`meva.motion.synthetic.synthetic_corpus` (body model built once, outside the
timing) and the real-time factor (seconds of motion generated per second of compute).
"""

from __future__ import annotations

import argparse
import logging
import time

from machine_peak import log_not_gemm_work, measure_peaks

from meva.geometry.body import BodyModel
from meva.motion.synthetic import synthetic_corpus

log = logging.getLogger("bench_synthetic")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--clips", type=int, default=60)
    parser.add_argument("--seconds", type=float, default=10.0)
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    logging.basicConfig(level=logging.INFO, format="%(message)s")
    peaks = measure_peaks()
    body = BodyModel.builtin()
    subjects = max(1, args.clips // 4)
    times = []
    for _ in range(args.repeats):
        start = time.perf_counter()
        clips = synthetic_corpus(
            "train",
            subjects_per_split={"train": subjects},
            clips_per_subject=args.clips // subjects,
            seconds=args.seconds,
            body=body,
        )
        times.append(time.perf_counter() - start)
    best = min(times)
    motion = sum(c.duration for c in clips)
    log.info(
        "synthetic_corpus: %d clips × %.0f s (%d frames) in %.2f s (best of %d: %s); "
        "%.0f× real time",
        len(clips),
        args.seconds,
        sum(c.num_frames for c in clips),
        best,
        args.repeats,
        ", ".join(f"{t:.2f}" for t in times),
        motion / best,
    )
    log_not_gemm_work("synthetic_corpus", peaks)


if __name__ == "__main__":
    main()
