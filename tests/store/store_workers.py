"""Code run in child processes by the store tests (importable by multiprocessing's spawn)."""

from __future__ import annotations

import os
import sys
import time
from pathlib import Path

from meva.store import FileLock, RunStore, run_stage, stage_key

RACE_CONFIG = {"vae": {"latent": 32}, "seed": 0}


def race_for_key(root: str, calls_file: str, barrier, results) -> None:
    """Wait for the other racer, then ask for the same key; report metrics and outcome."""

    def train(artifact, resume):
        with open(calls_file, "a") as stream:
            stream.write(f"{os.getpid()} resume={resume}\n")
        time.sleep(0.5)  # long enough that the other racer arrives while this one computes
        artifact.write_bytes("model.bin", b"weights")
        return {"trained_by": os.getpid()}

    key = stage_key("vae", RACE_CONFIG, {})
    barrier.wait(timeout=60)
    result = run_stage(RunStore(Path(root)), "vae", key, RACE_CONFIG, train, lock_timeout=60)
    results.put((os.getpid(), result.outcome.value, result.metrics))


def hold_lock_forever(path: str) -> None:
    """Take the lock, say so on stdout, and sleep until killed."""
    with FileLock(Path(path), timeout=10):
        sys.stdout.write("locked\n")
        sys.stdout.flush()
        time.sleep(600)


if __name__ == "__main__":
    hold_lock_forever(sys.argv[1])
