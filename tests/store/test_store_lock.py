"""The per-key file lock, and two processes racing for one key."""

from __future__ import annotations

import multiprocessing
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import store_workers

from meva.store import FileLock, LockTimeoutError, RunStore, stage_key

SRC_DIR = Path(__file__).resolve().parents[2] / "src"


def test_second_lock_times_out_naming_the_file_and_holder_then_succeeds(tmp_path):
    path = tmp_path / "vae" / "vae-0123456789abcdef.lock"
    with FileLock(path, timeout=1) as first:
        assert first.held and path.is_file()
        start = time.monotonic()
        with pytest.raises(LockTimeoutError) as error, FileLock(path, timeout=0.3):
            pass
        assert time.monotonic() - start >= 0.3
        assert str(path) in str(error.value) and f"pid {os.getpid()}" in str(error.value)
    assert not first.held
    with FileLock(path, timeout=0) as again:
        assert again.held
    with pytest.raises(ValueError, match="timeout: expected None or seconds >= 0"):
        FileLock(path, timeout=-1)


def test_lock_of_a_sigkilled_holder_is_released(tmp_path):
    path = tmp_path / "held.lock"
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(SRC_DIR), *sys.path])}
    command = [sys.executable, store_workers.__file__, str(path)]
    with subprocess.Popen(command, stdout=subprocess.PIPE, env=env, text=True) as holder:
        try:
            assert holder.stdout.readline() == "locked\n"
            with pytest.raises(LockTimeoutError, match=f"pid {holder.pid}"), FileLock(path, 0.2):
                pass
        finally:
            holder.send_signal(signal.SIGKILL)
            holder.wait(timeout=30)
    with FileLock(path, timeout=5) as lock:
        assert lock.held


def test_two_processes_racing_for_one_key_compute_it_once(tmp_path):
    context = multiprocessing.get_context("spawn")
    barrier, results = context.Barrier(2), context.Queue()
    calls = tmp_path / "calls.txt"
    racers = [
        context.Process(
            target=store_workers.race_for_key,
            args=(str(tmp_path / "runs"), str(calls), barrier, results),
        )
        for _ in range(2)
    ]
    for racer in racers:
        racer.start()
    reports = [results.get(timeout=120) for _ in racers]
    for racer in racers:
        racer.join(timeout=30)
        assert racer.exitcode == 0
    assert len(calls.read_text().splitlines()) == 1  # fn ran once
    trainer_pid = int(calls.read_text().split()[0])
    assert sorted(outcome for _, outcome, _ in reports) == ["computed", "reused"]
    assert all(metrics == {"trained_by": trainer_pid} for _, _, metrics in reports)
    key = stage_key("vae", store_workers.RACE_CONFIG, {})
    assert RunStore(tmp_path / "runs").artifact("vae", key).verify() == []
