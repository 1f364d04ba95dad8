"""What the run store holds for one planned run: status, metrics, failure reason, provenance.

:func:`lookup` turns a :class:`~meva.report.compose.RunPlan` into a :class:`RunResult` whose
``state`` is one of:

- ``done``: the table stage's artifact is done (its ``metrics.json`` is read);
- ``not run``: no artifact and no failure record;
- ``failed``: not done and a failure record says why (:mod:`meva.report.failures`);
- ``running``: partial and its key's lock is held by a live process;
- ``interrupted``: partial, lock free, no failure record (a rerun resumes it);
- ``broken``: done once, but files changed or went missing (``force=true`` recomputes);
- ``unreadable``: done, but ``metrics.json`` cannot be read.

The run store comes first; a run that is not done there is read from its latest ledger record
(:class:`~meva.report.ledger.Ledger`) when there is one, as ``done``. Either way a done run
carries what the ledger says about it: ``stale`` (the source files changed since the records of
its stages ran) and ``not_reproduced`` (failed verifications of those records), so a page reads
the same from the store as from the ledger alone.

:func:`metric_value` reads one number out of a stage's metrics, by the layout each stage writes
(``vae``: ``splits.<split>.<method>.<metric>``; ``eval``: ``test.<test set>.<metric>``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

from meva.report.compose import RunPlan
from meva.report.failures import read_failure
from meva.report.ledger import Ledger, LedgerRecord
from meva.store import LockTimeoutError, RunStore, Status

__all__ = ["STATES", "MissingMetricError", "RunResult", "lookup", "metric_value"]

STATES = ("done", "not run", "failed", "running", "interrupted", "broken", "unreadable")


class MissingMetricError(LookupError):
    """A done artifact whose metrics lack the number a table cell needs."""


@dataclass(frozen=True)
class RunResult:
    """The store's answer for one planned (row, seed)."""

    plan: RunPlan
    state: str
    reason: str = ""
    metrics: dict[str, Any] = field(default_factory=dict, repr=False)
    commit: str = ""
    test_cards: dict[str, str] = field(default_factory=dict)
    record: LedgerRecord | None = field(default=None, repr=False)  # read from it, not the store
    stale: tuple[str, ...] = ()  # source files (relative to src/) changed since it ran
    not_reproduced: tuple[str, ...] = ()  # failed verifications of its records

    @property
    def done(self) -> bool:
        return self.state == "done"

    @property
    def flags(self) -> tuple[str, ...]:
        """``stale`` and ``not reproduced``, where they apply (shown beside the row)."""
        return (("stale",) if self.stale else ()) + (
            ("not reproduced",) if self.not_reproduced else ()
        )

    @property
    def notes(self) -> str:
        """What the flags mean for this run, in one line (empty without flags)."""
        parts = [f"stale: changed since it ran: {', '.join(self.stale)}"] if self.stale else []
        return "; ".join([*parts, *self.not_reproduced])


def _lock_held(store: RunStore, stage: str, key: str) -> bool:
    path = store.lock_path(stage, key)
    if not path.is_file():
        return False
    lock = store.lock(stage, key, timeout=0)
    try:
        lock.acquire()
    except LockTimeoutError:
        return True
    lock.release()
    return False


def _commit(artifact: Any) -> str:
    try:
        git = artifact.read_json("provenance.json").get("git", {})
    except (OSError, ValueError, AttributeError):
        return "unknown"
    return _commit_text(git.get("commit", "unknown"), git.get("dirty"))


def _commit_text(commit: Any, dirty: Any) -> str:
    return f"{str(commit)[:12]}{' (dirty)' if dirty else ''}"


def _counted_card(protocol: Any, counts: Any) -> str | None:
    if not isinstance(protocol, str) or not isinstance(counts, dict):
        return None
    frames, sequences = counts.get("n_frames"), counts.get("n_sequences")
    if not all(isinstance(n, int) and not isinstance(n, bool) for n in (frames, sequences)):
        return None
    seams = counts.get("seam_fraction")
    if isinstance(seams, float) and math.isfinite(seams):
        protocol = f"{protocol} | {100 * seams:.1f} % of accel terms across a window seam"
    return f"{protocol} | {frames} frames, {sequences} sequences"


def _test_cards(artifact: Any, metrics: dict[str, Any]) -> dict[str, str]:
    """Eval artifacts: each test set's protocol card with its frame and sequence counts, from
    ``metrics.json`` (``protocol`` and ``counts``); artifacts evaluated before the eval stage
    wrote ``counts`` have the same cards in ``per_sequence.json`` (a ledger record: ``cards``)."""
    counts = metrics.get("counts")
    if isinstance(counts, dict):
        cards = {str(name): _counted_card(metrics.get("protocol"), c) for name, c in counts.items()}
        if cards and all(cards.values()):
            return cards
    if isinstance(artifact, LedgerRecord):
        return artifact.cards
    try:
        per_sequence = artifact.read_json("per_sequence.json")
    except (OSError, ValueError):
        return {}
    if not isinstance(per_sequence, dict):
        return {}
    return {name: entry["card"] for name, entry in per_sequence.items()
            if isinstance(entry, dict) and isinstance(entry.get("card"), str)}  # fmt: skip


def _ledger_notes(plan: RunPlan, ledger: Ledger | None) -> dict[str, tuple[str, ...]]:
    if ledger is None:
        return {}
    stages = [(p.stage, p.key) for p in plan.stages]
    return {"stale": ledger.stale(stages), "not_reproduced": ledger.not_reproduced(stages)}


def _from_record(plan: RunPlan, record: LedgerRecord, ledger: Ledger) -> RunResult:
    metrics = record.metrics
    cards = _test_cards(record, metrics) if plan.stage == "eval" else {}
    provenance = record.provenance
    return RunResult(plan, "done", metrics=metrics, test_cards=cards, record=record,
                     commit=_commit_text(provenance.get("commit", "unknown"),
                                         provenance.get("dirty")),
                     **_ledger_notes(plan, ledger))  # fmt: skip


def lookup(plan: RunPlan, ledger: Ledger | None = None) -> RunResult:
    """Find ``plan``'s table-stage artifact in its run store, else its record in ``ledger``,
    and say where it stands."""
    store = RunStore(plan.runs_dir)
    artifact = store.artifact(plan.stage, plan.key)
    status = artifact.status
    if status is Status.DONE:
        try:
            metrics = artifact.read_json("metrics.json")
        except (OSError, ValueError) as error:
            return RunResult(plan, "unreadable", f"metrics.json: {error}")
        if not isinstance(metrics, dict):
            return RunResult(plan, "unreadable", "metrics.json does not hold a mapping")
        cards = _test_cards(artifact, metrics) if plan.stage == "eval" else {}
        return RunResult(plan, "done", metrics=metrics, commit=_commit(artifact), test_cards=cards,
                         **_ledger_notes(plan, ledger))  # fmt: skip
    record = None if ledger is None else ledger.latest(plan.stage, plan.key)
    if record is not None:
        return _from_record(plan, record, ledger)
    if status is Status.BROKEN:
        problems = "; ".join(artifact.verify()) or "manifest mismatch"
        return RunResult(plan, "broken", f"{problems} (rerun with force=true to recompute)")
    if status is Status.PARTIAL and _lock_held(store, plan.stage, plan.key):
        return RunResult(plan, "running", "another process holds its lock")
    for stage in reversed(plan.stages):  # the table stage's record, else an upstream one
        record = read_failure(plan.runs_dir, stage.stage, stage.key)
        if record is not None and store.artifact(stage.stage, stage.key).status is not Status.DONE:
            return RunResult(plan, "failed", record["reason"])
    if status is Status.PARTIAL:
        return RunResult(plan, "interrupted", "started, not finished; a rerun resumes it")
    return RunResult(plan, "not run")


def metric_value(
    metrics: dict[str, Any], stage: str, source: str, metric: str, method: str = "vae"
) -> float:
    """One metric of a stage's ``metrics.json``; raises :class:`MissingMetricError` naming the
    missing path (or the non-numeric, non-finite value)."""
    path = ["splits", source, method, metric] if stage == "vae" else ["test", source, metric]
    node: Any = metrics
    for i, part in enumerate(path):
        if not isinstance(node, dict) or part not in node:
            have = sorted(node) if isinstance(node, dict) else type(node).__name__
            raise MissingMetricError(
                f"metrics.json has no {'.'.join(path[: i + 1])} (found: {have})"
            )
        node = node[part]
    if isinstance(node, bool) or not isinstance(node, int | float):
        raise MissingMetricError(f"metrics.json {'.'.join(path)} is not a number: {node!r}")
    value = float(node)
    if not math.isfinite(value):
        raise MissingMetricError(f"metrics.json {'.'.join(path)} is not finite: {value!r}")
    return value
