"""Long-sequence inference throughput: batched windows vs one window at a time.

A stand-in temporal model of the paper's STE size (MEVA_REFERENCE §3.3: 2-layer bidirectional GRU
2048→1024, tanh, Linear 2048→2048, residual; ~42 M parameters) runs over one long sequence of
random 2048-d features through :func:`meva.evaluation.windows.run_windowed`, once with up to
``--chunk-size`` windows per batch and once with one window per call (the original code's loop),
in the same process. Reports frames/s for both, their ratio, the peak number of windows the model
held at once, the largest window batch in MiB, and that both give the same output.

The one-window loop is slow on a small CPU (seconds per window), so by default it runs on the
first ``--loop-frames`` frames of the same sequence (its cost per frame does not depend on the
length); ``--loop-frames 0`` runs it on the whole sequence.

    python tests/benchmarks/bench_windows.py                 # 10,000 frames, W=90, O=10, cut
    python tests/benchmarks/bench_windows.py --frames 2000   # quicker
"""

from __future__ import annotations

import argparse
import logging
import resource
import time

import torch
from machine_peak import count_flops, log_fraction, measure_peaks
from torch import nn

from meva.evaluation.windows import plan_windows, run_windowed

log = logging.getLogger("bench_windows")

FEATURE_DIM = 2048
HIDDEN = 1024


class StandInSTE(nn.Module):
    """Bidirectional 2-layer GRU(2048→1024) → tanh → Linear(2048, 2048) + input, (B, T, 2048)."""

    def __init__(self) -> None:
        super().__init__()
        self.gru = nn.GRU(FEATURE_DIM, HIDDEN, num_layers=2, bidirectional=True, batch_first=True)
        self.linear = nn.Linear(2 * HIDDEN, FEATURE_DIM)

    def forward(self, features: torch.Tensor) -> torch.Tensor:
        """(B, T, 2048) → (B, T, 2048)."""
        hidden, _ = self.gru(features)
        return self.linear(torch.tanh(hidden)) + features


class CountingModel:
    """Wraps the model and records the largest batch of windows it was given."""

    def __init__(self, model: nn.Module) -> None:
        self.model = model
        self.max_windows = 0
        self.max_batch_bytes = 0

    def __call__(self, batch: torch.Tensor) -> torch.Tensor:
        self.max_windows = max(self.max_windows, batch.shape[0])
        self.max_batch_bytes = max(self.max_batch_bytes, batch.numel() * batch.element_size())
        return self.model(batch)


def _timed(fn: CountingModel, features: torch.Tensor, args: argparse.Namespace, chunk: int):
    start = time.perf_counter()
    out = run_windowed(fn, features, args.window, args.overlap, args.seam, chunk, progress=True)
    return out, time.perf_counter() - start


def main() -> None:
    """Run the benchmark and log the figures."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=10_000)
    parser.add_argument("--window", type=int, default=90)
    parser.add_argument("--overlap", type=int, default=10)
    parser.add_argument("--seam", default="cut", choices=("none", "cut", "blend"))
    parser.add_argument("--chunk-size", type=int, default=32)
    parser.add_argument("--loop-frames", type=int, default=1000,
                        help="frames for the one-window loop (0: all)")  # fmt: skip
    parser.add_argument("--threads", type=int, default=0, help="torch threads (0: torch default)")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    logging.basicConfig(level=logging.INFO, format="%(message)s")
    if args.threads:
        torch.set_num_threads(args.threads)
    peaks = measure_peaks()
    torch.manual_seed(args.seed)
    model = StandInSTE().eval()
    params = sum(p.numel() for p in model.parameters())
    features = torch.randn(args.frames, FEATURE_DIM)
    plan = plan_windows(args.frames, args.window, args.overlap, args.seam)
    log.info(
        "STE stand-in: %.1f M parameters, %d threads; N=%d, W=%d, O=%d, seam=%s: %d windows",
        params / 1e6, torch.get_num_threads(), args.frames, args.window, args.overlap, args.seam,
        plan.num_windows,
    )  # fmt: skip
    with torch.no_grad():  # warm-up (allocator, kernels)
        model(features[None, : args.window])

    batched_fn = CountingModel(model)
    batched, t_batched = _timed(batched_fn, features, args, args.chunk_size)
    loop_frames = args.frames if args.loop_frames <= 0 else min(args.loop_frames, args.frames)
    loop_fn = CountingModel(model)
    looped, t_loop = _timed(loop_fn, features[:loop_frames], args, 1)

    # Frames before the prefix's end-aligned window come from the same windows in both runs.
    prefix_plan = plan_windows(loop_frames, args.window, args.overlap, args.seam)
    last = prefix_plan.pieces[-1]
    same = prefix_plan.starts[last.window] + last.local_start if loop_frames < args.frames else None
    diff = (batched[:same] - looped[:same]).abs().max().item()
    sample = features[: 4 * args.window]  # FLOPs per frame, counted on a sample
    per_frame = count_flops(lambda: _timed(CountingModel(model), sample, args, 1)) / len(sample)
    peak_rss_mib = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    log.info("batched (chunk_size=%d): %.1f s, %.0f frames/s, peak %d windows at once (%.1f MiB "
             "of window inputs)", args.chunk_size, t_batched, args.frames / t_batched,
             batched_fn.max_windows, batched_fn.max_batch_bytes / 2**20)  # fmt: skip
    log.info("one window at a time (%d frames): %.1f s, %.0f frames/s, peak %d window at once",
             loop_frames, t_loop, loop_frames / t_loop, loop_fn.max_windows)  # fmt: skip
    ratio = (args.frames / t_batched) / (loop_frames / t_loop)
    log.info("throughput ratio batched / loop: %.2fx; max |difference| of outputs on shared "
             "windows: %.2e; output %s; peak RSS %.0f MiB", ratio, diff, tuple(batched.shape),
             peak_rss_mib)  # fmt: skip
    log_fraction("batched", int(per_frame * args.frames), t_batched, "fp32", peaks)
    log_fraction("loop", int(per_frame * loop_frames), t_loop, "fp32", peaks)


if __name__ == "__main__":
    main()
