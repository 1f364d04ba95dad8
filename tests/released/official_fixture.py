"""The released files rebuilt from ``../shared/data/official_parity`` (what the original MEVA and
VIBE code computes), for the parity tests: each state dict filled by the fixture's recipe, in
the released containers (torch.save of ``gen_state_dict``; the VAE a plain pickle of
``model_dict``), and the original's outputs."""

from __future__ import annotations

import json
import pickle
from pathlib import Path

import numpy as np
import pytest
import torch

PARITY = Path(__file__).resolve().parents[2] / ".." / "shared" / "data" / "official_parity"


def official_outputs() -> dict[str, np.ndarray]:
    """The fixture's arrays (skips the test without ``../shared/data``)."""
    if not (PARITY / "official_outputs.npz").is_file():
        pytest.skip(f"no official parity fixture at {PARITY} (../shared/data is not here)")
    with np.load(PARITY / "official_outputs.npz") as z:
        return {k: z[k] for k in z.files}


def _filled(entries: list, seed: int, given: dict[str, np.ndarray], buffers: set[str]) -> dict:
    """The README's recipe: entry i from default_rng([seed, i]), uniform in ±1/√fan_in."""
    state = {}
    for i, (key, shape) in enumerate(entries):
        if key in buffers:
            state[key] = torch.from_numpy(given[key].copy())
            continue
        rng = np.random.default_rng([seed, i])
        bound = 1 / np.sqrt(shape[1]) if len(shape) >= 2 else 0.05
        state[key] = torch.from_numpy(((rng.random(shape) * 2 - 1) * bound).astype(np.float32))
    return state


def released_files(folder: Path) -> dict[str, Path]:
    """Write ``meva.pth.tar``, ``vibe.pth.tar`` and ``vae.p`` into ``folder``; returns them by
    kind (``meva``, ``vibe``, ``vae``), plus the body-model keys a real checkpoint carries."""
    given = official_outputs()
    layout = json.loads((PARITY / "layout.json").read_text())
    buffers = set(layout["buffers_given"])
    meva = _filled(layout["meva_gen_state_dict"], layout["seed"], given, buffers)
    vibe = _filled(layout["vibe_gen_state_dict"], layout["seed"] + 1, given, buffers)
    vae = {k.removeprefix("vae_model."): v for k, v in meva.items() if k.startswith("vae_model.")}
    # What the real files also hold: the body model's buffers (never used as a body).
    body = {"regressor.smpl.betas": torch.zeros(1, 10), "smpl.faces_tensor": torch.zeros(3, 3)}
    files = {"meva": folder / "meva.pth.tar", "vibe": folder / "vibe.pth.tar",
             "vae": folder / "vae.p"}  # fmt: skip
    for name, state in (("meva", meva), ("vibe", vibe)):
        torch.save({"gen_state_dict": {**state, **body}, "epoch": 31, "performance": 55.0,
                    "gen_optimizer": {"state": {}, "param_groups": []}}, files[name])  # fmt: skip
    with files["vae"].open("wb") as f:
        pickle.dump({"model_dict": vae}, f)
    return files
