"""Run store: stage keys, atomic artifacts, locks, resume and provenance.

``runs/<stage>/<key>/`` holds one stage run; :func:`run_stage` reuses a done artifact, resumes a
partial one, or computes a missing one, under a per-key inter-process lock. See ``docs/store.md``.
"""

from meva.store.artifact import Artifact, Status
from meva.store.atomic import atomic_write
from meva.store.keys import canonical_json, select, stage_key
from meva.store.lock import FileLock, LockTimeoutError
from meva.store.provenance import collect_provenance, fingerprint_file, fingerprint_files
from meva.store.store import (
    BrokenArtifactError,
    ConfigMismatchError,
    Outcome,
    RunStore,
    StageResult,
    run_stage,
)

__all__ = [
    "Artifact",
    "BrokenArtifactError",
    "ConfigMismatchError",
    "FileLock",
    "LockTimeoutError",
    "Outcome",
    "RunStore",
    "StageResult",
    "Status",
    "atomic_write",
    "canonical_json",
    "collect_provenance",
    "fingerprint_file",
    "fingerprint_files",
    "run_stage",
    "select",
    "stage_key",
]
