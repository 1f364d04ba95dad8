"""Posing speed of the built-in body: joints only (target: 10,000 frames in < 0.5 s on 2 cores).

    python tests/benchmarks/bench_body.py [--frames 10000] [--repeats 15] [--mesh-frames 1000]

Times, on random axis-angle poses: ``body.joints`` (the fast path: rest joints from the shape,
level-by-level forward kinematics, no skinning), ``body.common14``, and the full forward
(vertices) on ``--mesh-frames`` frames. The reference in the same run is forward kinematics
written the plain way: 4×4 homogeneous transforms chained joint by joint (24 sequential steps),
on the same rotation matrices. Calls alternate between ours and the reference so load from other
processes hits both alike; the script prints best and median wall times, the median ratio, and
the load average. ``body.joints`` is also timed on one intra-op thread: on a shared machine,
other processes delay torch's second thread at every parallel operation, which can make the
default two threads several times slower than one.
"""

from __future__ import annotations

import argparse
import logging
import os
import statistics
import time
from collections.abc import Callable

import torch
from machine_peak import count_flops, log_fraction, measure_peaks

from meva.geometry.body import BodyModel
from meva.geometry.rotations import aa_to_rotmat

log = logging.getLogger("bench_body")
TARGET_SECONDS = 0.5


def reference_joints(body: BodyModel, pose: torch.Tensor) -> torch.Tensor:
    """Joints by 4×4 transforms chained one joint at a time (the straightforward way)."""
    rotmats = aa_to_rotmat(pose)
    rest = body.rest_joints()
    n = pose.shape[0]
    transforms = []
    for j, p in enumerate(body.parents):
        local = torch.zeros(n, 4, 4, dtype=pose.dtype)
        local[:, :3, :3] = rotmats[:, j]
        local[:, :3, 3] = rest[j] - (rest[p] if p >= 0 else 0.0)
        local[:, 3, 3] = 1.0
        transforms.append(local if p < 0 else transforms[p] @ local)
    return torch.stack([t[:, :3, 3] for t in transforms], dim=1)


def _seconds(fn: Callable[..., object], *args: object) -> float:
    start = time.perf_counter()
    fn(*args)
    return time.perf_counter() - start


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=10_000)
    parser.add_argument("--repeats", type=int, default=15)
    parser.add_argument("--mesh-frames", type=int, default=1000)
    args = parser.parse_args()
    logging.basicConfig(level=logging.INFO, format="%(message)s")
    peaks = measure_peaks()
    body = BodyModel.builtin()
    gen = torch.Generator().manual_seed(0)
    pose = 0.4 * torch.randn(args.frames, 24, 3, generator=gen)
    with torch.no_grad():
        if (body.joints(pose[:64]) - reference_joints(body, pose[:64])).abs().max() > 1e-5:
            raise RuntimeError("body.joints disagrees with the reference forward kinematics")
        for _ in range(2):  # warm-up
            body.joints(pose), reference_joints(body, pose)
        ours, ref, c14, single = [], [], [], []
        threads = torch.get_num_threads()
        for _ in range(args.repeats):
            ours.append(_seconds(body.joints, pose))
            ref.append(_seconds(reference_joints, body, pose))
            c14.append(_seconds(body.common14, pose))
            torch.set_num_threads(1)  # this script's own setting, restored right after
            single.append(_seconds(body.joints, pose))
            torch.set_num_threads(threads)
        mesh_pose = pose[: args.mesh_frames]
        mesh = [_seconds(body, mesh_pose) for _ in range(3)]
        flops = {"ours": count_flops(lambda: body.joints(pose)),
                 "reference": count_flops(lambda: reference_joints(body, pose)),
                 "mesh": count_flops(lambda: body(mesh_pose))}  # fmt: skip
    ratios = [r / o for o, r in zip(ours, ref, strict=True)]
    load = os.getloadavg()[0]
    log.info("torch %s, %d intra-op threads, %d CPUs, load average (1 min) %.2f",
             torch.__version__, torch.get_num_threads(), os.cpu_count(), load)  # fmt: skip
    verdict = {True: "met", False: "MISSED"}
    log.info("body.joints, %d frames: best %.3f s, median %.3f s (target < %.1f s: best %s, "
             "median %s)", args.frames, min(ours), statistics.median(ours), TARGET_SECONDS,
             verdict[min(ours) < TARGET_SECONDS],
             verdict[statistics.median(ours) < TARGET_SECONDS])  # fmt: skip
    log.info("reference 4x4 chain, %d frames: best %.3f s, median %.3f s; speed-up (median of "
             "pairs) %.2fx", args.frames, min(ref), statistics.median(ref),
             statistics.median(ratios))  # fmt: skip
    log.info("body.joints on 1 intra-op thread, %d frames: best %.3f s, median %.3f s",
             args.frames, min(single), statistics.median(single))  # fmt: skip
    log.info("body.common14, %d frames: best %.3f s, median %.3f s",
             args.frames, min(c14), statistics.median(c14))  # fmt: skip
    log.info("body(pose) with %d vertices, %d frames: best %.3f s (%.0f frames/s)",
             body.num_vertices, len(mesh_pose), min(mesh), len(mesh_pose) / min(mesh))  # fmt: skip
    log_fraction("joints", flops["ours"], statistics.median(ours), "fp32", peaks)
    log_fraction("reference", flops["reference"], statistics.median(ref), "fp32", peaks)
    log_fraction("mesh", flops["mesh"], min(mesh), "fp32", peaks)


if __name__ == "__main__":
    main()
