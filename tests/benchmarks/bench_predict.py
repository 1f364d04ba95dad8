"""Throughput of ``stage=predict`` at the paper's sizes: 10,000 frames from a features file.

    python tests/benchmarks/bench_predict.py [--frames 10000] [--threads 0] [--repeats 3]

The model is MEVA as ``experiment=paper`` builds it (2048-d features, W = 90, the paper's STE,
E_motion, VAErecV2 and MRR sizes) with seeded random weights (the cost does not depend on the
values), saved as a video artifact's ``model.pt``. The timed part is what the predict stage
does after loading the model: read the ``.npz``, run every window (the eval protocol's W = 90,
O = 10, cut, batches of ``eval_chunk_size`` windows), forward kinematics, the cameras, and write
``<name>.npz`` and ``<name>.bvh`` (:func:`meva.export.predict_stage.run_predict_stage` with
``predict.preview=false``; the preview is excluded, as the target says). Logged: the load
average before the run, wall and CPU time per repeat, frames/s, and the model's share.
"""

from __future__ import annotations

import argparse
import logging
import os
import tempfile
import time
from pathlib import Path

from meva.third_party_notices import silence_third_party_notices

silence_third_party_notices()

import numpy as np  # noqa: E402
import torch  # noqa: E402
from hydra import compose, initialize_config_dir  # noqa: E402
from machine_peak import count_flops, log_fraction, measure_peaks  # noqa: E402

from meva.export.predict_stage import run_predict_stage  # noqa: E402
from meva.geometry.body import build_body_model  # noqa: E402
from meva.models.vae import MotionVAE  # noqa: E402
from meva.plain_config import plain  # noqa: E402
from meva.precision import PRECISIONS, run_precision  # noqa: E402
from meva.training.video_model import build_video_model, save_video_model  # noqa: E402

log = logging.getLogger("bench_predict")
CONF = Path(__file__).resolve().parents[2] / "conf"


def main() -> None:
    """Run the benchmark and log the figures."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=10_000)
    parser.add_argument("--threads", type=int, default=0, help="torch threads (0: default)")
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--precision", choices=PRECISIONS, default="auto")
    args = parser.parse_args()
    logging.basicConfig(level=logging.INFO, format="%(message)s")
    for name in ("meva.export.predict_stage", "meva.video.predict_input", "meva.store"):
        logging.getLogger(name).setLevel(logging.WARNING)
    if args.threads:
        torch.set_num_threads(args.threads)
    peaks = measure_peaks()
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        with initialize_config_dir(str(CONF), version_base="1.3"):
            cfg = compose("config", overrides=[
                "experiment=paper", "stage=predict", f"paths.root_dir={tmp}",
                f"predict.input={tmp}/long.npz", "predict.preview=false",
                f"precision={args.precision}",
            ])  # fmt: skip
        precision = run_precision(cfg)
        torch.manual_seed(0)
        body = build_body_model(**plain(cfg.body))
        vae_cfg = dict(plain(cfg.vae.model))
        dim = int(cfg.video.feature_dim)
        model = build_video_model(plain(cfg.model), dim, body, MotionVAE(**vae_cfg))
        params = sum(p.numel() for p in model.parameters()) / 1e6
        save_video_model(tmp / "model.pt", model, plain(cfg.model), vae_cfg, plain(cfg.body), dim,
                         "random", {"pa_mpjpe": 0.0})  # fmt: skip
        rng = np.random.default_rng(0)
        features = rng.normal(size=(args.frames, dim)).astype(np.float32)
        np.savez(tmp / "long.npz", features=features, fps=30.0)
        log.info("MEVA at paper sizes (%.1f M parameters, D=%d), %d torch threads, %d frames, "
                 "eval chunk %d windows, %s; load average %s", params, dim,
                 torch.get_num_threads(), args.frames, cfg.model.training.eval_chunk_size,
                 precision, " ".join(f"{x:.2f}" for x in os.getloadavg()))  # fmt: skip
        flops = count_flops(lambda: run_predict_stage(cfg, tmp / "count", tmp / "model.pt",
                                                      "video-bench"))  # fmt: skip
        for r in range(args.repeats):
            out = tmp / f"out{r}"
            start, cpu = time.perf_counter(), time.process_time()
            summary = run_predict_stage(cfg, out, tmp / "model.pt", "video-bench")
            wall, cpu = time.perf_counter() - start, time.process_time() - cpu
            model_s = summary["people"]["long"]["seconds"]
            log.info("repeat %d: %.2f s wall (%.1f CPU-s) → %.0f frames/s end to end; model + "
                     "FK %.2f s → %.0f frames/s; npz %.1f MB, bvh %.1f MB; load average %.2f",
                     r, wall, cpu, args.frames / wall, model_s, args.frames / model_s,
                     (out / "long.npz").stat().st_size / 1e6,
                     (out / "long.bvh").stat().st_size / 1e6, os.getloadavg()[0])  # fmt: skip
            log_fraction(f"repeat {r}", flops, wall, precision, peaks)


if __name__ == "__main__":
    main()
