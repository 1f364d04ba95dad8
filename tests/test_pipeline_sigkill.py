"""Issue #8 end to end: ``python src/run.py experiment=ci stage=vae`` SIGKILLed mid-training and
started again resumes from its ``last.ckpt`` and ends like an uninterrupted run of the same
command: the same files, step count, logged rows from the resume on, and weights.
tests/store/test_store_resume.py checks the same at the store level with a stand-in training
function."""

from __future__ import annotations

import csv
import json
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import torch

from meva.store import Artifact, RunStore, Status

ROOT = Path(__file__).resolve().parents[1]
# At ci sizes an epoch is 2 steps (vae.train.epoch_size 16 / batch_size 8), each ending with
# last.ckpt; 30 epochs leave the kill, right after the first one, well inside training.
EPOCHS = 30
STEPS = 2 * EPOCHS


def _command(root: Path, cache: Path) -> list[str]:
    return [sys.executable, str(ROOT / "src" / "run.py"), "experiment=ci", "trainer=ci",
            "stage=vae", f"paths.root_dir={root}", f"paths.cache_dir={cache}",
            f"vae.train.max_epochs={EPOCHS}"]  # fmt: skip


def _start(root: Path, cache: Path, log: Path) -> subprocess.Popen:
    """The command in its own process group (so the kill reaches all of it), output to ``log``."""
    env = {**os.environ, "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}
    root.mkdir(parents=True, exist_ok=True)
    with log.open("w") as stream:
        return subprocess.Popen(_command(root, cache), cwd=root, env=env, stdout=stream,
                                stderr=subprocess.STDOUT, start_new_session=True)  # fmt: skip


def _run(root: Path, cache: Path, log: Path) -> str:
    process = _start(root, cache, log)
    assert process.wait(timeout=300) == 0, log.read_text()[-3000:]
    return log.read_text()


def _artifact(root: Path) -> Artifact:
    (folder,) = (p for p in (root / "runs" / "vae").iterdir() if p.is_dir())
    return RunStore(root / "runs").artifact("vae", folder.name)


def _kill_after_first_checkpoint(root: Path, cache: Path, log: Path) -> int:
    """Start the command, SIGKILL its process group once the artifact has a ``last.ckpt``;
    returns the step that checkpoint was saved at."""
    process = _start(root, cache, log)
    deadline = time.monotonic() + 240
    while not list(root.glob("runs/vae/*/last.ckpt")):
        if process.poll() is not None or time.monotonic() > deadline:
            process.kill()
            pytest.fail(f"no last.ckpt before the run ended or 240 s passed:\n{log.read_text()}")
        time.sleep(0.01)
    os.killpg(process.pid, signal.SIGKILL)
    assert process.wait(timeout=30) == -signal.SIGKILL
    (last,) = root.glob("runs/vae/*/last.ckpt")  # Lightning renames it into place: complete
    return int(torch.load(last, map_location="cpu", weights_only=True)["global_step"])


def _csv_rows(path: Path) -> list[dict[str, str]]:
    with path.open(newline="") as stream:
        return list(csv.DictReader(stream))


def _layout(folder: Path) -> set[str]:
    """The artifact's files (relative paths); TensorBoard event files are named by time, host and
    process (a resumed run has one per process), so they count as one name."""
    files = (p.relative_to(folder).as_posix() for p in folder.rglob("*") if p.is_file())
    return {re.sub(r"events\.out\.tfevents\..*$", "events.out.tfevents.*", f) for f in files}


@pytest.mark.slow
def test_a_sigkilled_vae_run_resumes_from_last_ckpt_and_ends_like_an_uninterrupted_one(
    tmp_path: Path,
) -> None:
    cache = tmp_path / "cache"  # shared: the corpus is generated once (paths are not keyed)
    clean_root, killed_root = tmp_path / "clean", tmp_path / "killed"
    _run(clean_root, cache, tmp_path / "clean.log")

    killed_at = _kill_after_first_checkpoint(killed_root, cache, tmp_path / "killed.log")
    killed = _artifact(killed_root)
    assert killed.status is Status.PARTIAL
    assert 2 <= killed_at < STEPS  # a checkpoint was saved and training had not finished
    assert not (killed.path / "metrics.json").exists()

    restart = _run(killed_root, cache, tmp_path / "restart.log")
    assert f"resuming from last.ckpt (step {killed_at})" in restart, restart
    assert "from scratch" not in restart
    assert re.search(rf"vae {killed.key}: resumed", restart), restart

    clean = _artifact(clean_root)
    assert clean.key == killed.key  # the same command: the same stage key
    assert clean.status is Status.DONE and killed.status is Status.DONE
    assert _layout(killed.path) == _layout(clean.path)
    metrics = [json.loads((a.path / "metrics.json").read_text()) for a in (clean, killed)]
    assert metrics[0]["global_step"] == metrics[1]["global_step"] == STEPS
    assert json.loads((killed.path / "provenance.json").read_text())["resumed"] is True
    # The restarted run logs from the checkpoint's step on, the same rows as the uninterrupted
    # run (the killed process had not flushed its CSV rows: Lightning writes them every 100 steps).
    logged = [_csv_rows(a.path / "logs" / "metrics.csv") for a in (clean, killed)]
    assert logged[1] == [row for row in logged[0] if int(row["step"]) >= killed_at]

    # Training is deterministic on CPU, and a resume restores the RNG: the same final weights.
    def weights(artifact: Artifact) -> dict[str, torch.Tensor]:
        path = artifact.path / "last.ckpt"
        return torch.load(path, map_location="cpu", weights_only=True)["state_dict"]

    a, b = weights(clean), weights(killed)
    assert a.keys() == b.keys()
    for name in a:
        torch.testing.assert_close(a[name], b[name], rtol=0, atol=0, msg=name)
