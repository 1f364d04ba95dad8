"""Inference throughput of MEVA at the paper's sizes over one long sequence.

    python tests/benchmarks/bench_meva_infer.py [--frames 10000] [--chunk-size 64]
                                                [--precision auto|fp32|bf16-mixed]

Ours: :func:`meva.training.video_module.predict_sequence` runs **all windows of the sequence
batched** (at most ``--chunk-size`` windows per forward pass; W = 90, O = 10, the original's hard
cuts), then :func:`~meva.training.video_module.sequence_outputs` turns the stitched pose and
shape into common-14 joints. The reference is the original demo's loop: one window at a time
through the network written in the original's structure (``bench_meva_train.reference_forward``:
``nn.GRU``, a hand-stepped decoder with concatenation, the regressor concatenating at every
iteration, full skinning), each window's kept frames copied out. Both run the same weights in
eval mode under ``torch.no_grad``; the script checks that they give the same joints, and reports
frames/s for each and their ratio. The reference loop can run on the first ``--loop-frames``
frames only (its cost per frame does not depend on the length; 0 = the whole sequence). The
machine is shared, so the process's CPU time is reported too (with more than one thread it
includes the threads' busy waiting).

Ours runs at ``--precision`` (``auto``: bf16-mixed where the CPU has native bf16, as evaluation
does; the body model and the stitched outputs stay fp32); the reference stays fp32. Under
bf16 the joints are compared within ``--tolerance-mm`` (median and max reported). Both are also
given as a fraction of the machine's GEMM peak measured in the same run (``machine_peak.py``).
"""

from __future__ import annotations

import argparse
import logging
import time

from meva.third_party_notices import silence_third_party_notices

silence_third_party_notices()

import torch  # noqa: E402
from bench_meva_train import paper_meva, reference_forward  # noqa: E402
from machine_peak import count_flops, log_fraction, measure_peaks  # noqa: E402
from tqdm import tqdm  # noqa: E402

from meva.evaluation.windows import plan_windows  # noqa: E402
from meva.geometry.body import BodyModel  # noqa: E402
from meva.precision import PRECISIONS, resolve_precision  # noqa: E402
from meva.training.video_module import predict_sequence, sequence_outputs  # noqa: E402

log = logging.getLogger("bench_meva_infer")


def batched(model, features: torch.Tensor, args: argparse.Namespace) -> torch.Tensor:
    """Ours: all windows batched, stitched, then forward kinematics → joints (N, 14, 3)."""
    stitched = predict_sequence(model, features, args.window, args.overlap, "cut", args.chunk_size,
                                precision=args.precision)  # fmt: skip
    with torch.no_grad():
        return sequence_outputs(model.body, stitched)["joints3d"]


def one_window_loop(model, features: torch.Tensor, args: argparse.Namespace) -> torch.Tensor:
    """The original demo: one window per forward pass, original structure, kept frames copied."""
    plan = plan_windows(features.shape[0], args.window, args.overlap, "cut")
    out = torch.empty(features.shape[0], 14, 3)
    with torch.no_grad():
        windows = zip(plan.starts, plan.pieces, strict=True)
        bar = tqdm(windows, total=len(plan.starts), desc="one window at a time", unit="window",
                   disable=None)  # fmt: skip
        for start, piece in bar:
            joints = reference_forward(model, features[None, start : start + args.window])
            frames = slice(start + piece.local_start, start + piece.local_stop)
            out[frames] = joints["joints3d"][0, piece.local_start : piece.local_stop]
    return out


def main() -> None:
    """Run the benchmark and log the figures."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=10_000)
    parser.add_argument("--window", type=int, default=90)
    parser.add_argument("--overlap", type=int, default=10)
    parser.add_argument("--chunk-size", type=int, default=64)
    parser.add_argument("--loop-frames", type=int, default=0, help="frames for the loop (0: all)")
    parser.add_argument("--threads", type=int, default=0, help="torch threads (0: default)")
    parser.add_argument("--precision", choices=PRECISIONS, default="auto", help="ours only")
    parser.add_argument(
        "--tolerance-mm",
        type=float,
        default=5.0,
        help="bf16: largest median joint difference to the fp32 reference",
    )
    args = parser.parse_args()
    logging.basicConfig(level=logging.INFO, format="%(message)s")
    if args.threads:
        torch.set_num_threads(args.threads)
    args.precision = resolve_precision(args.precision)
    peaks = measure_peaks()
    model = paper_meva(BodyModel.builtin()).eval()
    features = torch.randn(args.frames, 2048, generator=torch.Generator().manual_seed(0))
    loop_frames = args.loop_frames or args.frames
    plan = plan_windows(args.frames, args.window, args.overlap, "cut")
    log.info("MEVA at paper sizes, eval mode, %d threads; %d frames → %d windows of %d "
             "(overlap %d, cut); batches of ≤ %d windows; ours at %s", torch.get_num_threads(),
             args.frames, plan.num_windows, args.window, args.overlap, args.chunk_size,
             args.precision)  # fmt: skip
    batched(model, features[: 4 * args.window], args)  # warm-up
    sample = features[: 10 * args.window]  # FLOPs per frame, counted on a sample
    flops_ours = count_flops(lambda: batched(model, sample, args)) / sample.shape[0]
    flops_ref = count_flops(lambda: one_window_loop(model, sample, args)) / sample.shape[0]

    start, cpu = time.perf_counter(), time.process_time()
    ours = batched(model, features, args)
    ours_s, ours_cpu = time.perf_counter() - start, time.process_time() - cpu
    start, cpu = time.perf_counter(), time.process_time()
    ref = one_window_loop(model, features[:loop_frames], args)
    ref_s, ref_cpu = time.perf_counter() - start, time.process_time() - cpu

    # Same windows (when the loop covers the whole sequence) → same joints.
    compare = ours[:loop_frames] if loop_frames == args.frames else None
    if compare is not None and args.precision == "fp32":
        err = (compare - ref).abs().max().item()
        if err > 1e-4:
            raise AssertionError(f"batched and one-window outputs differ by {err} m")
        log.info("Same joints: max difference %.2e m", err)
    elif compare is not None:
        per_joint = 1000 * (compare - ref).norm(dim=-1)
        median, worst = per_joint.median().item(), per_joint.max().item()
        if median > args.tolerance_mm:
            raise AssertionError(f"bf16 joints differ from fp32 by a median {median:.2f} mm")
        log.info("bf16 against the fp32 reference: joint difference median %.2f mm, 99th "
                 "percentile %.2f mm, max %.2f mm", median,
                 per_joint.flatten().quantile(0.99).item(), worst)  # fmt: skip
    ours_fps, ref_fps = args.frames / ours_s, loop_frames / ref_s
    log.info("batched (ours):        %.1f s → %.0f frames/s (%.1f CPU-s)", ours_s, ours_fps,
             ours_cpu)  # fmt: skip
    log.info("one window at a time:  %.1f s for %d frames → %.0f frames/s (%.1f CPU-s)", ref_s,
             loop_frames, ref_fps, ref_cpu)  # fmt: skip
    log_fraction("batched", int(flops_ours * args.frames), ours_s, args.precision, peaks)
    log_fraction("one-window", int(flops_ref * loop_frames), ref_s, "fp32", peaks)
    log.info("speed-up: %.2f× wall, %.2f× CPU time", ours_fps / ref_fps,
             (ref_cpu / loop_frames) / (ours_cpu / args.frames))  # fmt: skip


if __name__ == "__main__":
    main()
