"""The machine's matrix-product peak and a benchmark's fraction of it, measured in the same run.

Every speed benchmark calls :func:`measure_peaks` on its own thread count before timing and
:func:`log_fraction` after: a throughput is then read against what the CPU can do (fp32 and
bf16 GEMM, best of a few 2048² products) as well as against the benchmark's reference.
The work's FLOPs are counted by :func:`count_flops` (torch's ``FlopCounterMode``, which sees
every matrix product, including the in-place ``addmm_`` / ``baddbmm_`` of the fused GRU
loops, registered here); element-wise work is not counted, so a fraction is of the GEMM peak.
"""

from __future__ import annotations

import logging
import time
from collections.abc import Callable
from dataclasses import dataclass

import torch
from torch.utils.flop_counter import FlopCounterMode

log = logging.getLogger("machine_peak")

_aten = torch.ops.aten


def _addmm_inplace_flops(self_shape, a_shape, b_shape, *args, out_shape=None, **kwargs) -> int:
    return 2 * a_shape[0] * a_shape[1] * b_shape[1]


def _baddbmm_inplace_flops(self_shape, a_shape, b_shape, *args, out_shape=None, **kwargs) -> int:
    return 2 * a_shape[0] * a_shape[1] * a_shape[2] * b_shape[2]


_IN_PLACE = {_aten.addmm_: _addmm_inplace_flops, _aten.baddbmm_: _baddbmm_inplace_flops}


@dataclass(frozen=True)
class Peaks:
    """GEMM throughput of this machine on ``threads`` torch threads, in GFLOP/s."""

    threads: int
    fp32: float
    bf16: float

    def of(self, precision: str) -> float:
        """The peak that bounds work run at ``precision`` (``fp32`` | ``bf16-mixed``)."""
        return self.bf16 if precision == "bf16-mixed" else self.fp32


def _gemm_rate(dtype: torch.dtype, size: int, reps: int) -> float:
    a = torch.randn(size, size).to(dtype)
    b = torch.randn(size, size).to(dtype)
    a @ b  # warm-up: oneDNN picks and JITs its kernel
    best = float("inf")
    for _ in range(reps):
        start = time.perf_counter()
        a @ b
        best = min(best, time.perf_counter() - start)
    return 2 * size**3 / best / 1e9


def measure_peaks(size: int = 2048, reps: int = 5) -> Peaks:
    """fp32 and bf16 GEMM peaks (best of ``reps`` ``size``² products) on the current threads."""
    peaks = Peaks(torch.get_num_threads(), _gemm_rate(torch.float32, size, reps),
                  _gemm_rate(torch.bfloat16, size, reps))  # fmt: skip
    log.info("machine peak on %d threads (best of %d %d² GEMMs): fp32 %.0f GFLOP/s, bf16 %.0f "
             "GFLOP/s (%.2f×)", peaks.threads, reps, size, peaks.fp32, peaks.bf16,
             peaks.bf16 / peaks.fp32)  # fmt: skip
    return peaks


def count_flops(work: Callable[[], object]) -> int:
    """Matrix-product FLOPs of one call of ``work`` (forward and, if it runs one, backward)."""
    with FlopCounterMode(display=False, custom_mapping=_IN_PLACE) as counter:
        work()
    return int(counter.get_total_flops())


def log_not_gemm_work(name: str, peaks: Peaks) -> None:
    """For a benchmark whose work is not matrix products (parsing, generation, I/O): say so
    beside the peak, instead of a fraction that would read as an efficiency."""
    log.info("%s: not matrix-product work; the GEMM peak (fp32 %.0f, bf16 %.0f GFLOP/s) does not "
             "bound it", name, peaks.fp32, peaks.bf16)  # fmt: skip


def log_fraction(name: str, flops: int, seconds: float, precision: str, peaks: Peaks) -> float:
    """Log (and return) the achieved GFLOP/s of ``flops`` in ``seconds`` as a share of the
    ``precision``'s peak."""
    rate = flops / seconds / 1e9
    share = rate / peaks.of(precision)
    log.info("%-9s %.0f GFLOP/s = %.0f %% of the %s peak (%.1f GFLOP per unit of work)", name,
             rate, 100 * share, "bf16" if precision == "bf16-mixed" else "fp32",
             flops / 1e9)  # fmt: skip
    return share
