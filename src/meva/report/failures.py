"""Why a run failed: one small JSON record per stage key, written where the run store keeps locks.

A stage that raises leaves its artifact ``partial`` (or never starts it), which says nothing
about why. So every run the report starts records its failure beside the artifacts it did not
finish, ``<runs_dir>/<stage>/<key>.failure.json`` (next to ``<key>.lock``; the store lists only
folders, so the file is invisible to it), with the exception, the last traceback lines and the
command. :class:`FailureRecorder` does this inside ``python src/run.py -m`` jobs as a Hydra
callback, on this machine or a cluster node alike; in-process runs call :func:`record_failure`.
A record is only read for an artifact that is not ``done``, so a later successful run makes it
moot without deleting anything.
"""

from __future__ import annotations

import json
import logging
import traceback
from collections.abc import Sequence
from datetime import datetime, timezone
from pathlib import Path
from typing import Any

from hydra.core.utils import JobReturn, JobStatus
from hydra.experimental.callback import Callback
from omegaconf import DictConfig

from meva.pipeline import StagePlan, plan_stages
from meva.store import RunStore, Status, atomic_write

__all__ = ["FailureRecorder", "failure_path", "read_failure", "record_failure"]

log = logging.getLogger(__name__)

FAILURE_SUFFIX = ".failure.json"
_TRACEBACK_LINES = 12


def failure_path(runs_dir: Path, stage: str, key: str) -> Path:
    """Where the failure record of ``stage`` ``key`` lives."""
    return Path(runs_dir) / stage / f"{key}{FAILURE_SUFFIX}"


def record_failure(
    runs_dir: Path, stages: Sequence[StagePlan], error: BaseException, command: str
) -> list[Path]:
    """Write a record for every planned stage that is not done; returns the written paths.

    The first unfinished stage is the one that raised; the later ones name it as the cause.
    """
    store = RunStore(Path(runs_dir))
    tail = traceback.format_exception(type(error), error, error.__traceback__)
    lines = "".join(tail).rstrip().splitlines()[-_TRACEBACK_LINES:]
    message = f"{type(error).__name__}: {' '.join(str(error).split())}"
    written, failed = [], None
    for plan in stages:
        if store.artifact(plan.stage, plan.key).status is Status.DONE:
            continue
        reason = message if failed is None else f"upstream {failed} failed: {message}"
        failed = failed or f"{plan.stage} {plan.key}"
        record = {"stage": plan.stage, "key": plan.key, "reason": reason, "traceback": lines,
                  "command": command,
                  "failed_at": datetime.now(timezone.utc).isoformat()}  # fmt: skip
        path = failure_path(runs_dir, plan.stage, plan.key)
        path.parent.mkdir(parents=True, exist_ok=True)
        with atomic_write(path, "w") as stream:
            json.dump(record, stream, indent=2)
        written.append(path)
    return written


def read_failure(runs_dir: Path, stage: str, key: str) -> dict[str, Any] | None:
    """The failure record of ``stage`` ``key``, or None (an unreadable one says so)."""
    path = failure_path(runs_dir, stage, key)
    if not path.is_file():
        return None
    try:
        record = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, json.JSONDecodeError) as error:
        return {"reason": f"failure record {path.name} is unreadable: {error}", "path": str(path)}
    if not isinstance(record, dict) or not isinstance(record.get("reason"), str):
        return {"reason": f"failure record {path.name} has no reason", "path": str(path)}
    return record | {"path": str(path)}


class FailureRecorder(Callback):
    """Hydra callback: after a failed job, :func:`record_failure` for the job's stages.

    Added to ``src/run.py -m`` by the report's runner as
    ``+hydra.callbacks.meva_report_failures._target_=meva.report.failures.FailureRecorder``.
    """

    def on_job_end(self, config: DictConfig, job_return: JobReturn, **kwargs: Any) -> None:
        """Record the job's failure (a completed job writes nothing)."""
        if job_return.status is not JobStatus.FAILED:
            return
        error = job_return._return_value  # the exception Hydra caught; .return_value re-raises
        if not isinstance(error, BaseException):
            return
        cfg = job_return.cfg
        overrides = " ".join(job_return.overrides or [])
        try:
            stages = plan_stages(cfg)
            paths = record_failure(Path(str(cfg.paths.runs_dir)), stages, error,
                                   f"python src/run.py {overrides}")  # fmt: skip
        except Exception as problem:  # a callback must never hide the job's own error
            log.error("could not record the failure of job [%s]: %r", overrides, problem)
            return
        log.info("recorded the failure of job [%s] in %s", overrides, ", ".join(map(str, paths)))
