"""Helpers of the report tests: plans of composed rows, and done artifacts with chosen metrics
(so the generator is tested without training)."""

from __future__ import annotations

import importlib.util
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

from meva.report.compose import RowComposer, RunPlan
from meva.store import Artifact, RunStore, run_stage

ROOT = Path(__file__).resolve().parents[2]
# src/report.py as a module (it is a script, not part of the package): its command-line parser.
_REPORT_CLI = importlib.util.spec_from_file_location("report_cli", ROOT / "src" / "report.py")
report_cli = importlib.util.module_from_spec(_REPORT_CLI)
_REPORT_CLI.loader.exec_module(report_cli)
ABLATIONS = ROOT / "ablations"
CARD = "joints=common14 | pelvis=mid(2,3) | test card"


def plan_of(composer: RowComposer, stage: str, overrides: list[str], seed: int = 0,
            row_id: str = "row") -> RunPlan:  # fmt: skip
    plan = composer.plan(stage, row_id, overrides, seed, f"test, row '{row_id}'")
    assert isinstance(plan, RunPlan), plan
    return plan


def eval_metrics(mpjpe: float, pa_mpjpe: float, accel_error: float) -> dict[str, Any]:
    """What the eval stage writes, with chosen numbers (studio = wild + 1)."""
    wild = {"mpjpe": mpjpe, "pa_mpjpe": pa_mpjpe, "accel_error": accel_error}
    return {"protocol": CARD, "model": "meva",
            "test": {"wild": wild, "studio": {k: v + 1 for k, v in wild.items()}}}  # fmt: skip


def vae_metrics(base: float) -> dict[str, Any]:
    """What the vae stage writes: per held-out split, the VAE and its references."""

    def entry(offset: float) -> dict[str, float]:
        return {"mpjpe": base + offset, "pa_mpjpe": base / 2 + offset, "accel_error": 3 + offset}

    splits = {s: {"vae": entry(i), "static_oracle": entry(10 + i), "pca": entry(20 + i),
                  "frames": 300 + i} for i, s in enumerate(("val", "test"))}  # fmt: skip
    return {"protocol": {"joint_set": "common14", "window": 30}, "splits": splits}


def make_done(plan: RunPlan, metrics: Mapping[str, Any],
              write: Callable[[Artifact], None] | None = None) -> Artifact:  # fmt: skip
    """A done artifact of ``plan``'s table stage under its real key, holding ``metrics``."""
    stage = plan.stage_plan

    def fn(artifact: Artifact, resume: bool) -> Mapping[str, Any]:
        if write is not None:
            write(artifact)
        return metrics

    result = run_stage(RunStore(plan.runs_dir), stage.stage, stage.key, stage.config, fn,
                       upstream=stage.upstream)  # fmt: skip
    return result.artifact
