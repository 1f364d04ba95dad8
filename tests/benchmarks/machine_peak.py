"""The machine's matrix-product peak and a benchmark's fraction of it, measured in the same run.

Every speed benchmark calls :func:`measure_peaks` on its own thread count before timing and
:func:`log_fraction` after: a throughput is then read against what the CPU can do (fp32 and
bf16 GEMM, best of a few 2048² products) as well as against the benchmark's reference.

The bf16 GEMM is timed only where ``meva.precision.hardware_bf16`` finds native bf16 (a CPU with
AVX512-BF16 or AMX): elsewhere torch emulates it at well under 1 GFLOP/s, so the five products
would take minutes and measure nothing a benchmark should be read against; the peak is then
"no native bf16" (``Peaks.bf16 is None``) and a bf16 throughput is reported as emulated, without
a share. The peaks are measured once per process and thread count (:func:`measure_peaks` caches
them), so benchmarks run in one process pay for them once.
The work's FLOPs are counted by :func:`count_flops` (torch's ``FlopCounterMode``, which sees
every matrix product, including the in-place ``addmm_`` / ``baddbmm_`` of the fused GRU
loops, registered here); element-wise work is not counted, so a fraction is of the GEMM peak.
"""

from __future__ import annotations

import functools
import logging
import time
from collections.abc import Callable
from dataclasses import dataclass

import torch
from torch.utils.flop_counter import FlopCounterMode

from meva import precision as meva_precision

log = logging.getLogger("machine_peak")

_aten = torch.ops.aten


def _addmm_inplace_flops(self_shape, a_shape, b_shape, *args, out_shape=None, **kwargs) -> int:
    return 2 * a_shape[0] * a_shape[1] * b_shape[1]


def _baddbmm_inplace_flops(self_shape, a_shape, b_shape, *args, out_shape=None, **kwargs) -> int:
    return 2 * a_shape[0] * a_shape[1] * a_shape[2] * b_shape[2]


_IN_PLACE = {_aten.addmm_: _addmm_inplace_flops, _aten.baddbmm_: _baddbmm_inplace_flops}


@dataclass(frozen=True)
class Peaks:
    """GEMM throughput of this machine on ``threads`` torch threads, in GFLOP/s; ``bf16`` is
    ``None`` where the CPU has no native bf16 (it was not timed)."""

    threads: int
    fp32: float
    bf16: float | None

    def of(self, precision: str) -> float | None:
        """The peak that bounds work run at ``precision`` (``fp32`` | ``bf16-mixed``); ``None``
        for bf16 on a CPU without native bf16."""
        return self.bf16 if precision == "bf16-mixed" else self.fp32

    def describe_bf16(self) -> str:
        """The bf16 peak as a log phrase: its rate and ratio to fp32, or that there is none."""
        if self.bf16 is None:
            return "bf16 not timed (no native bf16: AVX512-BF16/AMX absent, torch would emulate it)"
        return f"bf16 {self.bf16:.0f} GFLOP/s ({self.bf16 / self.fp32:.2f}×)"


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
    """fp32 GEMM peak, and bf16 where the CPU runs it natively (best of ``reps`` ``size``²
    products), on the current thread count; measured once per process and thread count."""
    native_bf16 = meva_precision.hardware_bf16("cpu")
    return _measure_peaks(torch.get_num_threads(), size, reps, native_bf16)


@functools.cache
def _measure_peaks(threads: int, size: int, reps: int, native_bf16: bool) -> Peaks:
    """:func:`measure_peaks` for one thread count (the cache key: torch threads change rates)."""
    bf16 = _gemm_rate(torch.bfloat16, size, reps) if native_bf16 else None
    peaks = Peaks(threads, _gemm_rate(torch.float32, size, reps), bf16)
    log.info("machine peak on %d threads (best of %d %d² GEMMs): fp32 %.0f GFLOP/s, %s",
             peaks.threads, reps, size, peaks.fp32, peaks.describe_bf16())  # fmt: skip
    return peaks


def count_flops(work: Callable[[], object]) -> int:
    """Matrix-product FLOPs of one call of ``work`` (forward and, if it runs one, backward)."""
    with FlopCounterMode(display=False, custom_mapping=_IN_PLACE) as counter:
        work()
    return int(counter.get_total_flops())


def log_not_gemm_work(name: str, peaks: Peaks) -> None:
    """For a benchmark whose work is not matrix products (parsing, generation, I/O): say so
    beside the peak, instead of a fraction that would read as an efficiency."""
    log.info("%s: not matrix-product work; the GEMM peak (fp32 %.0f GFLOP/s, %s) does not "
             "bound it", name, peaks.fp32, peaks.describe_bf16())  # fmt: skip


def log_fraction(
    name: str, flops: int, seconds: float, precision: str, peaks: Peaks
) -> float | None:
    """Log (and return) the achieved GFLOP/s of ``flops`` in ``seconds`` as a share of the
    ``precision``'s peak; for bf16 on a CPU without native bf16 the rate is logged as emulated
    and no share is returned (``None``): there is no native peak to read it against."""
    rate = flops / seconds / 1e9
    peak = peaks.of(precision)
    if peak is None:
        log.info("%-9s %.0f GFLOP/s in emulated bf16 (no native bf16 on this CPU: no peak to "
                 "compare with; %.1f GFLOP per unit of work)", name, rate,
                 flops / 1e9)  # fmt: skip
        return None
    share = rate / peak
    log.info("%-9s %.0f GFLOP/s = %.0f %% of the %s peak (%.1f GFLOP per unit of work)", name,
             rate, 100 * share, "bf16" if precision == "bf16-mixed" else "fp32",
             flops / 1e9)  # fmt: skip
    return share
