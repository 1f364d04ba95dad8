"""Run the rows a report is missing: grouped into Hydra multiruns of ``src/run.py``.

:func:`missing_plans` picks the runs to start (``not run``, ``failed``, ``interrupted``; never a
``running`` one, never a ``broken`` one, which needs ``force=true`` by hand), once per key across
tables, and drops a ``vae``-table run whose VAE an ``eval`` run trains anyway.
:func:`group_plans` turns them into few commands: runs that share their overrides become one
sweep over their seeds, and sweeps that differ only in one ``+ablation=NAME`` become one sweep
``+ablation=a,b,c``. :func:`run_groups` starts each as ``python src/run.py -m ...`` from the
project root, so the Hydra launcher decides where jobs run (``hydra/launcher=local_parallel``, or
a SLURM launcher): the report only reads the store afterwards. Each job records its own failure
(:class:`~meva.report.failures.FailureRecorder`). :func:`run_in_process` is the same without a
subprocess (tests, debugging).
"""

from __future__ import annotations

import copy
import logging
import re
import subprocess
import sys
import time
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from omegaconf import OmegaConf

from meva.report.compose import RunPlan, run_command
from meva.report.failures import record_failure
from meva.report.results import RunResult

__all__ = ["FAILURE_CALLBACK", "GroupOutcome", "JobGroup", "group_plans", "missing_plans",
           "run_groups", "run_in_process"]  # fmt: skip

log = logging.getLogger(__name__)

RUNNABLE_STATES = ("not run", "failed", "interrupted")
FAILURE_CALLBACK = (
    "+hydra.callbacks.meva_report_failures._target_=meva.report.failures.FailureRecorder"
)
_ABLATION = re.compile(r"\+ablation=([A-Za-z0-9_]+)")


@dataclass(frozen=True)
class JobGroup:
    """One multirun: shared overrides, an optional ``+ablation`` sweep, and a seed sweep."""

    overrides: tuple[str, ...]
    ablations: tuple[str, ...]
    seeds: tuple[int, ...]
    plans: tuple[RunPlan, ...]

    @property
    def sweep(self) -> list[str]:
        """The overrides of ``src/run.py -m`` (without launcher or callback)."""
        out = list(self.overrides)
        if self.ablations:
            out.append("+ablation=" + ",".join(self.ablations))
        out.append("seed=" + ",".join(map(str, self.seeds)))
        return out

    @property
    def command(self) -> str:
        """The command a person types (from the project root) to run this group."""
        return run_command(self.sweep, multirun=True)


@dataclass(frozen=True)
class GroupOutcome:
    """How one group's subprocess ended."""

    group: JobGroup
    returncode: int
    seconds: float


def missing_plans(results: Iterable[RunResult]) -> list[RunPlan]:
    """The plans to run, once per table-stage key, in first-seen order (see the module doc)."""
    chosen: dict[str, RunPlan] = {}
    for result in results:
        if result.state in RUNNABLE_STATES:
            chosen.setdefault(result.plan.key, result.plan)
    trained = {p.keys.get("vae") for p in chosen.values() if p.stage == "eval"}
    return [p for p in chosen.values() if not (p.stage == "vae" and p.key in trained)]


def _split_ablation(overrides: Sequence[str]) -> tuple[tuple[str, ...], str | None]:
    ablations = [o for o in overrides if _ABLATION.fullmatch(o)]
    if len(ablations) != 1:
        return tuple(overrides), None
    rest = tuple(o for o in overrides if o != ablations[0])
    return rest, _ABLATION.fullmatch(ablations[0]).group(1)


def group_plans(plans: Sequence[RunPlan]) -> list[JobGroup]:
    """Group plans into multiruns (same overrides → a seed sweep; then one ablation sweep)."""
    by_overrides: dict[tuple[str, ...], list[RunPlan]] = {}
    for plan in plans:
        by_overrides.setdefault(plan.overrides, []).append(plan)
    merged: dict[tuple, JobGroup] = {}
    for overrides, members in by_overrides.items():
        seeds = tuple(sorted({p.seed for p in members}))
        rest, ablation = _split_ablation(overrides)
        if ablation is None:
            merged[("plain", overrides, seeds)] = JobGroup(overrides, (), seeds, tuple(members))
            continue
        key = ("ablation", rest, seeds)
        group = merged.get(key, JobGroup(rest, (), seeds, ()))
        merged[key] = JobGroup(rest, (*group.ablations, ablation), seeds,
                               (*group.plans, *members))  # fmt: skip
    return list(merged.values())


def run_groups(
    groups: Sequence[JobGroup], root: Path, launcher: Sequence[str] = ()
) -> list[GroupOutcome]:
    """Run each group as ``python src/run.py -m`` from ``root`` (output goes to this terminal).

    ``launcher`` holds Hydra overrides such as ``hydra/launcher=local_parallel`` (and the
    report's ``ledger_dir=`` / ``force_stale=true`` / ``ledger_arrays=[...]``, which no shown
    command carries). A group whose jobs fail returns non-zero; the store and the failure
    records say which run failed and why.
    """
    outcomes = []
    for i, group in enumerate(groups, 1):
        argv = [sys.executable, str(Path(root) / "src" / "run.py"), "-m", *group.sweep,
                *launcher, FAILURE_CALLBACK]  # fmt: skip
        log.info("[%d/%d] %s  (%d runs)", i, len(groups), group.command, len(group.plans))
        started = time.perf_counter()
        done = subprocess.run(argv, cwd=root, check=False)
        seconds = time.perf_counter() - started
        outcomes.append(GroupOutcome(group, done.returncode, seconds))
        level = logging.INFO if done.returncode == 0 else logging.WARNING
        log.log(level, "[%d/%d] exit code %d after %.0f s", i, len(groups), done.returncode,
                seconds)  # fmt: skip
    return outcomes


def run_in_process(
    plans: Sequence[RunPlan], extra: Mapping[str, Any] | None = None
) -> dict[str, str | None]:
    """Run each plan with :func:`meva.pipeline.run` here, its config updated with ``extra``
    (``ledger_dir``, ``force_stale``, ``ledger_arrays``: as the multiruns get them); returns
    key → error text (None: ok).

    A failure is recorded like a subprocess job's, and the next plan runs.
    """
    from meva.pipeline import run

    errors: dict[str, str | None] = {}
    for i, plan in enumerate(plans, 1):
        log.info("[%d/%d] in process: %s", i, len(plans), plan.command)
        cfg = copy.deepcopy(plan.cfg)
        for key, value in (extra or {}).items():
            OmegaConf.update(cfg, key, value, merge=False)
        try:
            run(cfg)
            errors[plan.key] = None
        except Exception as error:  # recorded and reported; the next row still runs
            log.exception("run %s failed", plan.command)
            record_failure(plan.runs_dir, plan.stages, error, plan.command)
            errors[plan.key] = f"{type(error).__name__}: {error}"
    return errors
