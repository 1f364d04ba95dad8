"""Verification by recomputation: ``python src/report.py verify=KEY``.

:func:`verify` finds the latest ledger record of ``KEY``, the report row whose stages include
it (composed with the report's experiment and overrides, at the record's precision, so the key
is the record's), recomputes that stage and its upstream stages from scratch in a scratch run
store and cache (temp folders), and compares the metrics (:func:`compare_metrics`):

- **identical** (every value, strings included) when this machine has the record's CPU class,
  precision, torch version and torch threads: the same code then computes the same floats;
- else within :data:`RTOL` / :data:`ATOL` on every number, integers exact (docs/report.md,
  "Verification": the tolerance and why).

Timings (``*_seconds``) are never compared. The outcome is written beside the record
(:func:`~meva.report.ledger.write_verification`); a record that does not reproduce is flagged on
its page from then on. The record itself is never touched.
"""

from __future__ import annotations

import copy
import logging
import math
import tempfile
from collections.abc import Mapping
from dataclasses import dataclass, replace
from datetime import datetime, timezone
from pathlib import Path
from typing import Any

from omegaconf import OmegaConf

from meva.report.compose import RunPlan
from meva.report.generate import ReportSettings, plan_every_row, settings_out
from meva.report.ledger import (
    LEDGER_DIR,
    Ledger,
    LedgerRecord,
    record_provenance,
    write_verification,
)
from meva.store import RunStore
from meva.store.artifact import METRICS_NAME, PROVENANCE_NAME, Status

__all__ = ["ATOL", "RTOL", "Verification", "compare_metrics", "verify"]

log = logging.getLogger(__name__)

# Across CPU classes, torch versions or thread counts: |ours − recorded| <= ATOL + RTOL·|recorded|.
RTOL = 0.10
ATOL = 1.0
_SAME = ("cpu_class", "precision", "torch", "threads")  # what must match for identical floats
_TARGET = {"vae": "vae", "video": "video", "eval": "eval"}  # stage= of src/run.py
_MAX_LISTED = 50


@dataclass(frozen=True)
class Verification:
    """One verification: its outcome (as written beside the record) and that file."""

    record: LedgerRecord
    outcome: dict[str, Any]
    path: Path

    @property
    def reproduced(self) -> bool:
        return self.outcome["outcome"] == "reproduced"


def _leaves(obj: Any, prefix: str = "") -> dict[str, Any]:
    if isinstance(obj, Mapping):
        out: dict[str, Any] = {}
        for key, value in obj.items():
            out.update(_leaves(value, f"{prefix}{key}."))
        return out
    return {prefix.rstrip("."): obj}


def _number(value: Any) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool)


def _same(a: Any, b: Any) -> bool:
    if _number(a) and _number(b) and math.isnan(a) and math.isnan(b):
        return True
    return type(a) is type(b) and a == b


def compare_metrics(
    recorded: Mapping[str, Any], recomputed: Mapping[str, Any], exact: bool
) -> list[str]:
    """The differences between two ``metrics.json`` (empty: reproduced), one line each.

    ``exact``: every leaf identical. Else numbers within :data:`ATOL` + :data:`RTOL` · |recorded|
    (integers and NaN exact) and non-numbers not compared (protocol text, checkpoint names).
    Leaves named ``*_seconds`` (timings) are skipped either way.
    """
    ours, theirs = _leaves(recomputed), _leaves(recorded)
    differences = []
    for path in sorted(set(ours) | set(theirs)):
        if path.rsplit(".", 1)[-1].endswith("_seconds"):
            continue
        if path not in ours or path not in theirs:
            differences.append(f"{path}: only in the {'record' if path in theirs else 'rerun'}")
            continue
        old, new = theirs[path], ours[path]
        if _same(old, new):
            continue
        if exact:
            differences.append(f"{path}: recorded {old!r}, recomputed {new!r}")
        elif _number(old) and _number(new):
            if isinstance(old, int) and isinstance(new, int):
                differences.append(f"{path}: recorded {old}, recomputed {new} (integers: exact)")
            elif math.isnan(old) or math.isnan(new) or abs(new - old) > ATOL + RTOL * abs(old):
                differences.append(f"{path}: recorded {old!r}, recomputed {new!r} (beyond "
                                   f"{ATOL:g} + {RTOL:.0%} of the recorded value)")  # fmt: skip
    return differences


def _environment(provenance: Mapping[str, Any]) -> dict[str, Any]:
    return {k: provenance.get(k) for k in ("commit", "dirty", *_SAME)}


def _find_plan(settings: ReportSettings, record: LedgerRecord) -> tuple[RunPlan, str]:
    precision = record.provenance.get("precision") or record.data["config"].get("precision")
    # The record's precision, once (a report built with precision=fp32 already names it).
    others = tuple(o for o in settings.overrides if not o.startswith("precision="))
    composed = replace(settings, seeds="all" if isinstance(settings.seeds, str) else settings.seeds,
                       overrides=(*others, f"precision={precision}"))  # fmt: skip
    for plan in plan_every_row(composed):
        stages = {p.key: p.stage for p in plan.stages}
        if record.key in stages:
            return plan, stages[record.key]
    raise ValueError(
        f"verify={record.key}: no row of this report (experiment={settings.experiment}, "
        f"overrides {list(settings.overrides)}) plans it; give the experiment and overrides the "
        "report was built with"
    )


def _recompute(plan: RunPlan, stage: str, scratch: Path) -> tuple[dict, dict]:
    """Run ``plan`` up to ``stage`` in a scratch store; returns its metrics and provenance."""
    from meva.pipeline import plan_stages, run

    cfg = copy.deepcopy(plan.cfg)
    for key, value in {"stage": _TARGET[stage], "paths.runs_dir": str(scratch / "runs"),
                       "paths.cache_dir": str(scratch / "cache"), "force": False,
                       "ledger_dir": None, "force_stale": False}.items():  # fmt: skip
        OmegaConf.update(cfg, key, value, merge=False)
    key = next(p.key for p in plan_stages(cfg) if p.stage == stage)
    if key != plan.keys[stage]:
        raise RuntimeError(f"verify: the scratch run plans {key}, not {plan.keys[stage]}")
    run(cfg)
    artifact = RunStore(scratch / "runs").artifact(stage, key)
    if artifact.status is not Status.DONE:
        raise RuntimeError(f"verify: the recomputed {stage} {key} is {artifact.status.value}")
    return artifact.read_json(METRICS_NAME), artifact.read_json(PROVENANCE_NAME)


def verify(settings: ReportSettings, key: str, scratch: Path | None = None) -> Verification:
    """Recompute the recorded run ``key`` from scratch and write the outcome beside its record.

    ``scratch``: the folder for the scratch run store (default: a temp folder, removed after).
    Raises ``ValueError`` when the ledger has no record of ``key`` or no row plans it.
    """
    ledger = Ledger(settings_out(settings) / LEDGER_DIR, settings.source_dir)
    record = ledger.find(key)
    if record is None:
        raise ValueError(f"verify={key}: no record of it in the ledger {ledger.root}")
    if record.stage not in _TARGET:
        raise ValueError(f"verify={key}: a {record.stage} record is not a computation to repeat")
    plan, stage = _find_plan(settings, record)
    log.info("verify %s: recomputing it from scratch (%s)", key, plan.command)
    with tempfile.TemporaryDirectory(prefix="meva-verify-", dir=scratch) as folder:
        metrics, stored = _recompute(plan, stage, Path(folder))
    recorded, here = _environment(record.provenance), _environment(record_provenance(stored))
    exact = all(recorded[k] == here[k] for k in _SAME)
    differences = compare_metrics(record.metrics, metrics, exact)
    outcome = "reproduced" if not differences else "not reproduced"
    rule = "identical" if exact else f"within {ATOL:g} + {RTOL:.0%} of each recorded number"
    summary = (f"{rule}: {outcome}" if not differences else
               f"{rule}: {len(differences)} differ, first {differences[0]}")  # fmt: skip
    document = {
        "stage": record.stage, "key": record.key, "outcome": outcome, "comparison": rule,
        "tolerance": None if exact else {"rtol": RTOL, "atol": ATOL}, "summary": summary,
        "differences": differences[:_MAX_LISTED], "n_differences": len(differences),
        "verified_at": datetime.now(timezone.utc).isoformat(), "environment": here,
        "recorded_environment": recorded,
    }  # fmt: skip
    path = write_verification(ledger.root, record, document)
    log.log(logging.INFO if not differences else logging.ERROR, "verify %s: %s (%s)", key,
            summary, path.name)  # fmt: skip
    return Verification(record, document, path)
