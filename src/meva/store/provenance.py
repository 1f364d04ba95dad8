"""Provenance of an artifact: code version, package versions, data fingerprints, timings.

The record is free of machine paths and of the host name, so two machines running the same code
on the same data write provenance that differs only in timings and platform. The git commit is
``"unknown"`` (and ``dirty`` is ``None``) when git is not installed, the project is not a git
checkout (an installed wheel), or git refuses to answer.
"""

from __future__ import annotations

import hashlib
import importlib.metadata
import os
import platform
import subprocess
import sys
from collections.abc import Iterable, Mapping
from datetime import datetime
from pathlib import Path
from typing import Any

PROVENANCE_SCHEMA = 1
# Distributions whose versions decide results; missing ones are recorded as None.
TRACKED_PACKAGES: tuple[str, ...] = (
    "meva", "torch", "lightning", "hydra-core", "omegaconf", "numpy", "scipy", "pandas", "roma",
)  # fmt: skip
_CHUNK_BYTES = 1 << 20
_GIT_TIMEOUT_S = 10.0
# src/meva/store/provenance.py → the folder holding src/.
PROJECT_ROOT = Path(__file__).resolve().parents[3]


def sha256_file(path: Path) -> str:
    """Hex SHA-256 of a file's bytes, read in 1 MiB chunks (never the whole file in memory)."""
    digest = hashlib.sha256()
    with Path(path).open("rb") as stream:
        while chunk := stream.read(_CHUNK_BYTES):
            digest.update(chunk)
    return digest.hexdigest()


def fingerprint_file(path: Path) -> str:
    """A data file's fingerprint: ``'sha256:<hex>'`` of its bytes."""
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"fingerprint_file: {path} is not an existing file")
    return f"sha256:{sha256_file(path)}"


def fingerprint_files(paths: Iterable[Path], base: Path | None = None) -> dict[str, str]:
    """Fingerprints of files (folders are walked recursively), keyed by POSIX path under ``base``.

    ``base`` defaults to the deepest folder holding every given path, so the keys carry no
    machine-specific prefix. A path outside ``base`` raises ``ValueError``.
    """
    roots = [Path(path).resolve() for path in paths]
    if not roots:
        raise ValueError("fingerprint_files: expected at least one path")
    for path in roots:
        if not path.exists():
            raise FileNotFoundError(f"fingerprint_files: {path} does not exist")
    files = sorted({file for path in roots for file in _walk(path)})
    if base is None:
        base = Path(os.path.commonpath([p if p.is_dir() else p.parent for p in roots]))
    base = Path(base).resolve()
    out = {}
    for file in files:
        if not file.is_relative_to(base):
            raise ValueError(f"fingerprint_files: {file} is outside base {base}")
        out[file.relative_to(base).as_posix()] = fingerprint_file(file)
    return out


def _walk(path: Path) -> list[Path]:
    if path.is_file():
        return [path]
    return [file for file in path.rglob("*") if file.is_file()]


def git_state(project_root: Path = PROJECT_ROOT) -> dict[str, Any]:
    """``{"commit": sha or "unknown", "dirty": bool or None}`` for the project checkout."""
    top = _git(project_root, "rev-parse", "--show-toplevel")
    if top is None or Path(top).resolve() != Path(project_root).resolve():
        return {"commit": "unknown", "dirty": None}  # no git, or a repository around an install
    commit = _git(project_root, "rev-parse", "HEAD")
    status = _git(project_root, "status", "--porcelain")
    return {"commit": commit or "unknown", "dirty": None if status is None else bool(status)}


def _git(cwd: Path, *args: str) -> str | None:
    try:
        done = subprocess.run(
            ["git", *args],
            cwd=cwd,
            capture_output=True,
            text=True,
            timeout=_GIT_TIMEOUT_S,
            check=False,
        )
    except (OSError, subprocess.TimeoutExpired):
        return None
    return done.stdout.strip() if done.returncode == 0 else None


def package_versions(names: Iterable[str] = TRACKED_PACKAGES) -> dict[str, str | None]:
    """Installed version of each distribution (``None`` when it is not installed)."""
    versions: dict[str, str | None] = {}
    for name in names:
        try:
            versions[name] = importlib.metadata.version(name)
        except importlib.metadata.PackageNotFoundError:
            versions[name] = _source_version(name)
    return versions


def _source_version(name: str) -> str | None:
    """meva run from a checkout without ``pip install``: its ``__version__``."""
    if name != "meva":
        return None
    import meva

    return meva.__version__


def _accelerator() -> dict[str, Any]:
    torch = sys.modules.get("torch")  # never import torch just to describe it
    if torch is None:
        return {}
    from meva.precision import hardware_bf16  # imports torch: only once it is loaded

    info: dict[str, Any] = {
        "torch_cuda": torch.version.cuda,
        "torch_threads": torch.get_num_threads(),
        "cpu_capability": torch.backends.cpu.get_cpu_capability(),
        "cpu_bf16": hardware_bf16("cpu"),
    }  # fmt: skip
    if torch.cuda.is_available():
        info["devices"] = [torch.cuda.get_device_name(i) for i in range(torch.cuda.device_count())]
    return info


def collect_provenance(
    data_fingerprints: Mapping[str, str],
    *,
    started_at: datetime | None = None,
    finished_at: datetime | None = None,
    wall_time_s: float | None = None,
    project_root: Path = PROJECT_ROOT,
) -> dict[str, Any]:
    """The provenance record of one artifact, JSON-ready.

    Args:
        data_fingerprints: data name → fingerprint (a file hash from :func:`fingerprint_files`, or a
            generator description such as ``'synthetic:seed=0'``); names must not be absolute
            paths.
        started_at, finished_at: timezone-aware timestamps, recorded in ISO 8601.
        wall_time_s: seconds the stage ran in this session.
        project_root: the checkout whose git commit is recorded.
    """
    if not isinstance(data_fingerprints, Mapping):
        raise TypeError(
            f"data_fingerprints: expected a mapping name → fingerprint, "
            f"got {type(data_fingerprints).__name__}"
        )
    fingerprints = {}
    for name, value in data_fingerprints.items():
        if not isinstance(name, str) or not isinstance(value, str):
            raise TypeError(f"data_fingerprints: expected str → str, got {name!r}: {value!r}")
        if os.path.isabs(name):
            raise ValueError(
                f"data_fingerprints: {name!r} is an absolute path; name data relative to its "
                "data root so provenance stays machine-independent"
            )
        fingerprints[name] = value
    for label, stamp in (("started_at", started_at), ("finished_at", finished_at)):
        if stamp is not None and stamp.tzinfo is None:
            raise ValueError(f"{label}: expected a timezone-aware datetime, got {stamp!r}")
    return {
        "schema": PROVENANCE_SCHEMA,
        "git": git_state(project_root),
        "python": platform.python_version(),
        "packages": package_versions(),
        "platform": {
            "system": platform.system(),
            "release": platform.release(),
            "machine": platform.machine(),
            "cpu_count": os.cpu_count(),
            **_accelerator(),
        },
        "data": fingerprints,
        "started_at": None if started_at is None else started_at.isoformat(),
        "finished_at": None if finished_at is None else finished_at.isoformat(),
        "wall_time_s": wall_time_s,
    }
