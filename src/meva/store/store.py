"""The run store ``<root>/<stage>/<key>/`` and :func:`run_stage`, which reuses, resumes or computes.

``run_stage`` holds the key's exclusive lock (``<root>/<stage>/<key>.lock``) for the whole
decision and computation, so two processes asking for one key never both compute it: the second
waits, then reuses the finished artifact. Under the lock:

- ``done``: verified against its manifest and reused (logged ``reusing <stage> <key>``);
- ``broken``: :class:`BrokenArtifactError` naming the missing or changed files; ``force=True``
  recomputes. A broken artifact is never reused and never silently replaced;
- ``partial``: ``fn(artifact, resume=True)``, so the stage continues from
  ``artifact.last_checkpoint()``;
- ``missing``: ``config.yaml`` is written, then ``fn(artifact, resume=False)``;
- ``force=True``: the old folder (any status) is removed safely, then as ``missing``.

A stored ``config.yaml`` that disagrees with the requested config raises
:class:`ConfigMismatchError` (a hash collision, an edited file, or a changed key function).
After ``fn`` returns its metrics: ``metrics.json``, ``provenance.json``, then the DONE manifest.
If ``fn`` raises, the artifact stays partial and the next call resumes it.
"""

from __future__ import annotations

import enum
import logging
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from datetime import datetime, timezone
from pathlib import Path
from typing import Any

from meva.store.artifact import (
    CONFIG_NAME,
    METRICS_NAME,
    PROVENANCE_NAME,
    Artifact,
    Status,
)
from meva.store.keys import canonical_json, check_key, check_stage_name, stage_key, to_plain
from meva.store.lock import FileLock
from meva.store.provenance import collect_provenance

log = logging.getLogger(__name__)

StageFn = Callable[..., Mapping[str, Any]]
"""``fn(artifact: Artifact, resume: bool) -> metrics``; called as ``fn(artifact, resume=...)``."""

_MAX_LISTED_DIFFERENCES = 10


class BrokenArtifactError(ValueError):
    """A done artifact whose files no longer match its manifest."""


class ConfigMismatchError(ValueError):
    """A stored artifact whose ``config.yaml`` disagrees with the config asked for."""


class Outcome(str, enum.Enum):
    """What :func:`run_stage` did."""

    REUSED = "reused"
    COMPUTED = "computed"
    RESUMED = "resumed"
    RECOMPUTED = "recomputed"


@dataclass(frozen=True)
class StageResult:
    """The artifact of one stage, its metrics, and whether it was reused or computed."""

    artifact: Artifact
    metrics: dict[str, Any]
    outcome: Outcome

    @property
    def key(self) -> str:
        return self.artifact.key

    @property
    def reused(self) -> bool:
        return self.outcome is Outcome.REUSED


class RunStore:
    """Artifacts under ``root`` (created on first write): ``root/<stage>/<key>/``."""

    def __init__(self, root: Path) -> None:
        if not isinstance(root, str | Path):
            raise TypeError(f"root: expected a path, got {type(root).__name__}")
        self.root = Path(root).expanduser()
        if self.root.exists() and not self.root.is_dir():
            raise NotADirectoryError(f"run store root {self.root} exists and is not a folder")

    def __repr__(self) -> str:
        return f"RunStore({str(self.root)!r})"

    def artifact(self, stage: str, key: str) -> Artifact:
        """The artifact of ``stage`` under ``key`` (whatever its status)."""
        return Artifact(self.root, stage, key)

    def lock_path(self, stage: str, key: str) -> Path:
        """The lock file of one key: beside its folder, so deleting the folder keeps the lock."""
        return self.root / check_stage_name(stage) / f"{check_key(key)}.lock"

    def lock(self, stage: str, key: str, timeout: float | None = None) -> FileLock:
        """The exclusive inter-process lock of one key (a context manager)."""
        return FileLock(self.lock_path(stage, key), timeout=timeout)

    def artifacts(self, stage: str | None = None) -> list[Artifact]:
        """Every artifact folder in the store (or of one stage), sorted by stage and key."""
        stages = [check_stage_name(stage)] if stage is not None else self._stage_names()
        found = []
        for name in stages:
            folder = self.root / name
            if folder.is_dir():
                found += [
                    Artifact(self.root, name, entry.name)
                    for entry in sorted(folder.iterdir())
                    if entry.is_dir() and not entry.name.startswith(".")
                ]
        return found

    def _stage_names(self) -> list[str]:
        if not self.root.is_dir():
            return []
        return sorted(entry.name for entry in self.root.iterdir() if entry.is_dir())


def run_stage(
    store: RunStore,
    stage: str,
    key: str,
    config: Mapping[str, Any],
    fn: StageFn,
    force: bool = False,
    *,
    upstream: Mapping[str, str] | None = None,
    data_fingerprints: Mapping[str, str] | None = None,
    lock_timeout: float | None = None,
) -> StageResult:
    """Reuse, resume or compute the artifact of ``stage`` under ``key`` (module docstring).

    Args:
        store: the run store.
        stage: the stage name.
        key: ``stage_key(stage, config, upstream)``; any other value raises ``ValueError``.
        config: the stage's resolved config subset (what the key hashes).
        fn: ``fn(artifact, resume=bool) -> metrics``; writes its files into ``artifact``.
        force: recompute even if the artifact exists (removing the old folder first).
        upstream: upstream stage → key, as hashed into ``key``.
        data_fingerprints: recorded in provenance (see :func:`collect_provenance`).
        lock_timeout: seconds to wait for another process on the same key (``None``: forever).
    """
    upstream = dict(upstream or {})
    plain = to_plain(config, f"{stage} config")
    expected = stage_key(stage, plain, upstream)
    if key != expected:
        raise ValueError(
            f"key: {key!r} is not the key of this {stage} config and upstream {upstream} "
            f"(that is {expected!r}); compute it with stage_key(stage, config, upstream)"
        )
    artifact = store.artifact(stage, key)
    with store.lock(stage, key, timeout=lock_timeout):
        status = artifact.status
        outcome = Outcome.COMPUTED
        if force and status is not Status.MISSING:
            log.info("force=true: removing %s %s (%s) to recompute it", stage, key, status.value)
            artifact.delete()
            status, outcome = Status.MISSING, Outcome.RECOMPUTED
        if status is Status.BROKEN:
            raise BrokenArtifactError(_broken_message(artifact))
        if status is Status.DONE:
            _check_stored_config(artifact, plain, upstream)
            log.info("reusing %s %s", stage, key)
            return StageResult(artifact, artifact.read_json(METRICS_NAME), Outcome.REUSED)
        if status is Status.PARTIAL and not artifact.file(CONFIG_NAME).is_file():
            log.warning("%s %s has no %s: starting it afresh", stage, key, CONFIG_NAME)
            artifact.delete()
            status = Status.MISSING
        if status is Status.PARTIAL:
            _check_stored_config(artifact, plain, upstream)
            outcome = Outcome.RESUMED
        else:
            artifact.path.mkdir(parents=True, exist_ok=True)
            artifact.write_config(plain, upstream)
        return _compute(
            artifact, fn, outcome, upstream, data_fingerprints or {}, plain.get("precision")
        )


def _compute(
    artifact: Artifact,
    fn: StageFn,
    outcome: Outcome,
    upstream: Mapping[str, str],
    data_fingerprints: Mapping[str, str],
    precision: str | None,
) -> StageResult:
    resume = outcome is Outcome.RESUMED
    stale = artifact.remove_temp_files()
    if stale:
        log.info("removed temp files of an interrupted writer: %s", ", ".join(stale))
    if resume:
        last = artifact.last_checkpoint()
        log.info("resuming %s %s from %s", artifact.stage, artifact.key, last or "its start")
    else:
        log.info("computing %s %s in %s", artifact.stage, artifact.key, artifact.path)
    started_at, start = datetime.now(timezone.utc), time.monotonic()
    try:
        metrics = fn(artifact, resume=resume)
    except BaseException:
        log.error("%s %s failed; rerun to resume it", artifact.stage, artifact.key)
        raise
    if not isinstance(metrics, Mapping):
        raise TypeError(
            f"{artifact.stage} stage function: expected a metrics mapping, "
            f"got {type(metrics).__name__}"
        )
    wall_time_s = time.monotonic() - start
    artifact.write_json(METRICS_NAME, dict(metrics))
    provenance = collect_provenance(
        data_fingerprints,
        started_at=started_at,
        finished_at=datetime.now(timezone.utc),
        wall_time_s=wall_time_s,
    )
    provenance.update(
        stage=artifact.stage, key=artifact.key, upstream=dict(upstream), resumed=resume
    )
    if precision is not None:  # the config's resolved precision (meva.precision)
        provenance["precision"] = precision
    artifact.write_json(PROVENANCE_NAME, provenance)
    artifact.mark_done()
    log.info("%s %s done in %.1f s", artifact.stage, artifact.key, wall_time_s)
    return StageResult(artifact, artifact.read_json(METRICS_NAME), outcome)


def _broken_message(artifact: Artifact) -> str:
    problems = "\n  ".join(artifact.verify())
    return (
        f"{artifact.stage} artifact {artifact.key} at {artifact.path} is broken and will not be "
        f"reused:\n  {problems}\npass force=true to recompute it"
    )


def _check_stored_config(
    artifact: Artifact, config: Mapping[str, Any], upstream: Mapping[str, str]
) -> None:
    stored = artifact.read_config()
    differences = []
    if stored["stage"] != artifact.stage or stored["key"] != artifact.key:
        differences.append(f"stage/key {stored['stage']} {stored['key']}")
    if canonical_json(stored["upstream"]) != canonical_json(upstream):
        differences.append(f"upstream {stored['upstream']} (asked for {dict(upstream)})")
    differences += _differing_paths(stored["config"], config, "config")
    if differences:
        listed = "\n  ".join(differences[:_MAX_LISTED_DIFFERENCES])
        raise ConfigMismatchError(
            f"{artifact.file(CONFIG_NAME)} disagrees with the requested {artifact.stage} config "
            f"under the same key (a hash collision, an edited config.yaml, or a changed key "
            f"function); differing:\n  {listed}\nremove the folder or pass force=true to recompute"
        )


def _differing_paths(stored: Any, wanted: Any, where: str) -> list[str]:
    if isinstance(stored, dict) and isinstance(wanted, dict):
        paths = []
        for name in sorted(set(stored) | set(wanted)):
            if name not in stored or name not in wanted:
                paths.append(f"{where}.{name} (present on one side only)")
            else:
                paths += _differing_paths(stored[name], wanted[name], f"{where}.{name}")
        return paths
    if canonical_json({"v": stored}) != canonical_json({"v": wanted}):
        return [f"{where}: stored {stored!r}, asked for {wanted!r}"]
    return []
