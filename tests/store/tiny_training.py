"""A tiny resumable training stage, run as a script by the store's SIGKILL test.

``python tiny_training.py ROOT EVENTS --steps N --sleep S`` trains a 2-layer MLP with Adam through
``run_stage``, saving a checkpoint (model, optimiser, step) into ``artifact.checkpoint_dir`` after
every step and appending one JSON line per event to EVENTS (outside the artifact). Each step's
batch comes from a generator seeded by the step number, so a resumed run sees the same data as an
uninterrupted one and must end with the same weights.
"""

from __future__ import annotations

import argparse
import json
import logging
import time
from pathlib import Path

import torch

from meva.store import Artifact, RunStore, run_stage, stage_key

CONFIG = {"model": {"hidden": 16, "lr": 0.01}, "seed": 0}
BATCH = 32


def _event(events: Path, **fields) -> None:
    with events.open("a") as stream:
        stream.write(json.dumps(fields) + "\n")


def _batch(step: int) -> tuple[torch.Tensor, torch.Tensor]:
    generator = torch.Generator().manual_seed(1000 + step)
    x = torch.randn(BATCH, 4, generator=generator)
    return x, torch.sin(x.sum(dim=1, keepdim=True))


def train(artifact: Artifact, resume: bool, steps: int, sleep_s: float, events: Path) -> dict:
    torch.manual_seed(CONFIG["seed"])
    hidden = CONFIG["model"]["hidden"]
    model = torch.nn.Sequential(
        torch.nn.Linear(4, hidden), torch.nn.Tanh(), torch.nn.Linear(hidden, 1)
    )
    optimizer = torch.optim.Adam(model.parameters(), lr=CONFIG["model"]["lr"])
    done_steps = 0
    checkpoint = artifact.last_checkpoint() if resume else None
    if checkpoint is not None:
        state = torch.load(checkpoint, weights_only=True)
        model.load_state_dict(state["model"])
        optimizer.load_state_dict(state["optimizer"])
        done_steps = state["step"]
    _event(events, kind="start", resume=resume, from_step=done_steps)
    for step in range(done_steps + 1, steps + 1):
        x, y = _batch(step)
        loss = torch.nn.functional.mse_loss(model(x), y)
        optimizer.zero_grad()
        loss.backward()
        optimizer.step()
        state = {"step": step, "model": model.state_dict(), "optimizer": optimizer.state_dict()}
        with artifact.open_atomic(artifact.checkpoint_path(step)) as stream:
            torch.save(state, stream)
        _event(events, kind="checkpoint", step=step)
        time.sleep(sleep_s)
    with artifact.open_atomic("model.pt") as stream:
        torch.save(model.state_dict(), stream)
    x, y = _batch(0)
    with torch.no_grad():
        eval_loss = torch.nn.functional.mse_loss(model(x), y).item()
    return {"eval_loss": eval_loss, "steps": steps}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("root", type=Path)
    parser.add_argument("events", type=Path)
    parser.add_argument("--steps", type=int, required=True)
    parser.add_argument("--sleep", type=float, default=0.0)
    args = parser.parse_args()
    logging.basicConfig(level=logging.INFO)
    torch.set_num_threads(1)
    config = {**CONFIG, "steps": args.steps}
    result = run_stage(
        RunStore(args.root),
        "vae",
        stage_key("vae", config, {}),
        config,
        lambda artifact, resume: train(artifact, resume, args.steps, args.sleep, args.events),
    )
    _event(args.events, kind="finished", outcome=result.outcome.value)


if __name__ == "__main__":
    main()
