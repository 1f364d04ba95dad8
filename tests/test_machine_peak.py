"""The benchmarks' machine peak: bf16 timed only where the CPU runs it natively; once a process."""

from __future__ import annotations

import logging

import pytest
import torch
from torch.utils._python_dispatch import TorchDispatchMode

import meva.precision
from benchmarks import machine_peak


class _RecordMatmuls(TorchDispatchMode):
    """Records the dtype of every matrix product dispatched while active."""

    def __init__(self) -> None:
        super().__init__()
        self.dtypes: list[torch.dtype] = []

    def __torch_dispatch__(self, func, types, args=(), kwargs=None):
        if func.overloadpacket in (torch.ops.aten.mm, torch.ops.aten.matmul):
            self.dtypes.append(args[0].dtype)
        return func(*args, **(kwargs or {}))


@pytest.fixture(autouse=True)
def _fresh_cache():
    machine_peak._measure_peaks.cache_clear()
    yield
    machine_peak._measure_peaks.cache_clear()


def _fake_bf16(monkeypatch: pytest.MonkeyPatch, native: bool) -> None:
    monkeypatch.setattr(meva.precision, "hardware_bf16", lambda device_type="cpu": native)


def test_no_bf16_gemm_is_timed_without_native_bf16(monkeypatch, caplog) -> None:
    _fake_bf16(monkeypatch, native=False)
    caplog.set_level(logging.INFO, logger="machine_peak")
    with _RecordMatmuls() as record:
        peaks = machine_peak.measure_peaks(size=32, reps=2)
    assert record.dtypes == [torch.float32] * 3  # warm-up + 2 timed, fp32 only
    assert peaks.bf16 is None and peaks.fp32 > 0
    assert peaks.of("bf16-mixed") is None and peaks.of("fp32") == peaks.fp32
    assert "no native bf16" in caplog.text


def test_bf16_is_timed_where_native(monkeypatch) -> None:
    _fake_bf16(monkeypatch, native=True)
    with _RecordMatmuls() as record:
        peaks = machine_peak.measure_peaks(size=32, reps=2)
    assert sorted(record.dtypes, key=str) == sorted([torch.bfloat16] * 3 + [torch.float32] * 3,
                                                    key=str)  # fmt: skip
    assert peaks.bf16 is not None and peaks.bf16 > 0


def test_peaks_are_measured_once_per_process_and_thread_count(monkeypatch) -> None:
    _fake_bf16(monkeypatch, native=False)
    threads = torch.get_num_threads()
    with _RecordMatmuls() as record:
        first = machine_peak.measure_peaks(size=32, reps=1)
        second = machine_peak.measure_peaks(size=32, reps=1)
    assert second is first and len(record.dtypes) == 2
    try:
        torch.set_num_threads(1 if threads != 1 else 2)
        with _RecordMatmuls() as record:
            other = machine_peak.measure_peaks(size=32, reps=1)
        assert other.threads != first.threads and len(record.dtypes) == 2
    finally:
        torch.set_num_threads(threads)


def test_an_emulated_bf16_throughput_has_no_share(caplog) -> None:
    peaks = machine_peak.Peaks(threads=2, fp32=100.0, bf16=None)
    caplog.set_level(logging.INFO, logger="machine_peak")
    assert machine_peak.log_fraction("ours", 10**9, 0.1, "bf16-mixed", peaks) is None
    assert "emulated bf16" in caplog.text
    assert machine_peak.log_fraction("ours", 10**9, 0.1, "fp32", peaks) == pytest.approx(0.1)
