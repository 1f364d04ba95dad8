"""A training run SIGKILLed after its 3rd checkpoint resumes and ends like an uninterrupted run."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import torch

from meva.store import RunStore, Status, stage_key

HERE = Path(__file__).resolve().parent
SCRIPT = HERE / "tiny_training.py"
SRC_DIR = HERE.parents[1] / "src"
STEPS = 6
KEY = stage_key("vae", {"model": {"hidden": 16, "lr": 0.01}, "seed": 0, "steps": STEPS}, {})


def _launch(root: Path, events: Path, sleep_s: float) -> subprocess.Popen:
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(SRC_DIR), str(HERE)])}
    command = [sys.executable, str(SCRIPT), str(root), str(events), "--steps", str(STEPS)]
    with (events.parent / f"{events.stem}.log").open("a") as log_file:
        return subprocess.Popen(
            [*command, "--sleep", str(sleep_s)], env=env, stdout=log_file, stderr=log_file
        )


def _events(path: Path) -> list[dict]:
    if not path.exists():
        return []
    return [json.loads(line) for line in path.read_text().splitlines() if line.endswith("}")]


def _wait_for_checkpoint(events: Path, step: int, process: subprocess.Popen) -> None:
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline and process.poll() is None:
        if any(e == {"kind": "checkpoint", "step": step} for e in _events(events)):
            return
        time.sleep(0.02)
    pytest.fail(f"no checkpoint {step} within 60 s; see {events.with_suffix('.log')}")


def _finish(process: subprocess.Popen, events: Path) -> None:
    assert process.wait(timeout=120) == 0, (events.parent / f"{events.stem}.log").read_text()


def test_sigkilled_training_resumes_from_its_last_checkpoint_and_matches_a_clean_run(tmp_path):
    clean_root, killed_root = tmp_path / "clean", tmp_path / "killed"
    clean_events, killed_events = tmp_path / "clean.jsonl", tmp_path / "killed.jsonl"
    clean = _launch(clean_root, clean_events, sleep_s=0.0)
    victim = _launch(killed_root, killed_events, sleep_s=0.25)
    _wait_for_checkpoint(killed_events, 3, victim)
    victim.send_signal(signal.SIGKILL)
    victim.wait(timeout=30)

    killed = RunStore(killed_root).artifact("vae", KEY)
    assert killed.status is Status.PARTIAL
    saved = [e["step"] for e in _events(killed_events) if e["kind"] == "checkpoint"]
    assert saved[:3] == [1, 2, 3] and len(saved) < STEPS
    last_step = torch.load(killed.last_checkpoint(), weights_only=True)["step"]
    assert last_step >= 3 and last_step in (saved[-1], saved[-1] + 1)  # killed before its event

    _finish(_launch(killed_root, killed_events, sleep_s=0.0), killed_events)
    _finish(clean, clean_events)

    events = _events(killed_events)
    starts = [e for e in events if e["kind"] == "start"]
    assert starts == [
        {"kind": "start", "resume": False, "from_step": 0},
        {"kind": "start", "resume": True, "from_step": last_step},
    ]
    after_restart = events[events.index(starts[1]) + 1 :]
    resumed_steps = [e["step"] for e in after_restart if e["kind"] == "checkpoint"]
    assert resumed_steps == list(range(last_step + 1, STEPS + 1))
    assert after_restart[-1] == {"kind": "finished", "outcome": "resumed"}
    assert _events(clean_events)[-1] == {"kind": "finished", "outcome": "computed"}

    reference = RunStore(clean_root).artifact("vae", KEY)
    assert killed.status is Status.DONE and reference.status is Status.DONE
    assert killed.files() == reference.files()
    assert [name for name in killed.files() if name.startswith("checkpoints/")] == [
        f"checkpoints/step={step:08d}.ckpt" for step in range(1, STEPS + 1)
    ]
    assert sorted(os.listdir(killed.path)) == sorted(os.listdir(reference.path))
    assert killed.read_json("metrics.json") == reference.read_json("metrics.json")
    resumed_model = torch.load(killed.file("model.pt"), weights_only=True)
    clean_model = torch.load(reference.file("model.pt"), weights_only=True)
    assert all(torch.equal(resumed_model[name], clean_model[name]) for name in clean_model)
    assert killed.read_json("provenance.json")["resumed"] is True
