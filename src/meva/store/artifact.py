"""One stage artifact: the folder ``<root>/<stage>/<key>/``, its atomic files and its DONE manifest.

Layout (names are constants of this module)::

    config.yaml        {stage, key, upstream, config}: the resolved stage config, written at start
    checkpoints/       resume checkpoints, ``step=<N>.ckpt`` (Lightning's ``*step=N*.ckpt`` and
                       ``last.ckpt`` are understood too)
    logs/              the stage's own logs
    metrics.json       what the stage returned
    provenance.json    code and package versions, data fingerprints, timings
    DONE               the manifest, written last: every file above with its size and SHA-256

Status: ``missing`` (no folder), ``partial`` (started, no DONE: running elsewhere or interrupted),
``done`` (DONE present and every listed file matches it), ``broken`` (DONE present but a listed
file is missing or changed, or DONE is unreadable). Computing the status re-hashes the files.
"""

from __future__ import annotations

import contextlib
import enum
import json
import re
import secrets
import shutil
from collections.abc import Iterable, Iterator, Mapping
from datetime import datetime, timezone
from pathlib import Path, PurePosixPath
from typing import IO, Any

import yaml

from meva.documents import read_document
from meva.store.atomic import atomic_write, is_temp_name
from meva.store.keys import check_key, check_stage_name, to_plain
from meva.store.provenance import sha256_file

CONFIG_NAME = "config.yaml"
METRICS_NAME = "metrics.json"
PROVENANCE_NAME = "provenance.json"
MANIFEST_NAME = "DONE"
CHECKPOINT_DIR = "checkpoints"
LOG_DIR = "logs"
CHECKPOINT_SUFFIX = ".ckpt"
LAST_CHECKPOINT = "last.ckpt"
MANIFEST_SCHEMA = 1
_STEP_PATTERN = re.compile(r"step=(\d+)")


class Status(str, enum.Enum):
    """Where an artifact stands; see the module docstring."""

    MISSING = "missing"
    PARTIAL = "partial"
    DONE = "done"
    BROKEN = "broken"


class Artifact:
    """The folder of one stage run, addressed by stage name and key."""

    def __init__(self, root: Path, stage: str, key: str) -> None:
        self.stage = check_stage_name(stage)
        self.key = check_key(key)
        self.path = Path(root) / stage / key

    def __repr__(self) -> str:
        return f"Artifact({self.stage!r}, {self.key!r}, path={str(self.path)!r})"

    @property
    def checkpoint_dir(self) -> Path:
        """Folder for resume checkpoints (created on first use by the writer)."""
        return self.path / CHECKPOINT_DIR

    @property
    def log_dir(self) -> Path:
        """Folder for the stage's logs."""
        return self.path / LOG_DIR

    # --- status -------------------------------------------------------------------------------

    @property
    def status(self) -> Status:
        """``missing``, ``partial``, ``done`` or ``broken`` (re-hashes the files of a done one)."""
        if not self.path.exists():
            return Status.MISSING
        if not self.path.is_dir():
            return Status.BROKEN
        if not (self.path / MANIFEST_NAME).exists():
            return Status.PARTIAL
        return Status.BROKEN if self.verify() else Status.DONE

    def verify(self) -> list[str]:
        """Re-check the DONE manifest; return one line per problem (empty when intact)."""
        try:
            manifest = self.read_json(MANIFEST_NAME)
            files = manifest["files"]
            if not all(
                isinstance(entry["size"], int) and isinstance(entry["sha256"], str)
                for entry in files.values()
            ):
                raise ValueError("a file entry lacks an int size or a str sha256")
        except (OSError, ValueError, KeyError, TypeError, AttributeError) as error:
            return [f"{MANIFEST_NAME} manifest is unreadable: {error!r}"]
        if manifest.get("stage") != self.stage or manifest.get("key") != self.key:
            return [
                f"{MANIFEST_NAME} belongs to {manifest.get('stage')} {manifest.get('key')}, "
                f"not to {self.stage} {self.key} (was the folder renamed or copied?)"
            ]
        problems = []
        for name, entry in sorted(files.items()):
            file = self.path / name
            if not file.is_file():
                problems.append(f"{name}: missing")
            elif file.stat().st_size != entry["size"]:
                problems.append(
                    f"{name}: size changed (manifest {entry['size']} bytes, "
                    f"found {file.stat().st_size})"
                )
            elif sha256_file(file) != entry["sha256"]:
                problems.append(f"{name}: content changed (SHA-256 differs from the manifest)")
        return problems

    # --- files --------------------------------------------------------------------------------

    def file(self, name: str | Path) -> Path:
        """The path of ``name``: relative POSIX inside the artifact, or a path under ``self.path``
        (so ``open_atomic(artifact.checkpoint_path(3))`` works)."""
        if isinstance(name, Path) and name.is_absolute() and name.is_relative_to(self.path):
            name = name.relative_to(self.path).as_posix()
        parts = PurePosixPath(name).parts
        if (
            not parts
            or PurePosixPath(name).is_absolute()
            or any(part in ("..", ".") for part in parts)
            or "\\" in str(name)
        ):
            raise ValueError(
                f"name: expected a relative path inside the artifact such as 'metrics.json' "
                f"or 'checkpoints/step=3.ckpt', got {str(name)!r}"
            )
        return self.path.joinpath(*parts)

    @contextlib.contextmanager
    def open_atomic(self, name: str | Path, mode: str = "wb") -> Iterator[IO]:
        """Write ``name`` atomically: ``with a.open_atomic("m.pt") as f: torch.save(x, f)``."""
        path = self.file(name)
        if path == self.path / MANIFEST_NAME:
            raise ValueError(f"name: {MANIFEST_NAME} is written by mark_done() only")
        with atomic_write(path, mode) as stream:
            yield stream

    def write_bytes(self, name: str, data: bytes) -> Path:
        """Write ``data`` to ``name`` atomically; return the path."""
        with self.open_atomic(name, "wb") as stream:
            stream.write(data)
        return self.file(name)

    def write_text(self, name: str, text: str) -> Path:
        """Write UTF-8 ``text`` to ``name`` atomically; return the path."""
        with self.open_atomic(name, "w") as stream:
            stream.write(text)
        return self.file(name)

    def write_json(self, name: str, obj: Any) -> Path:
        """Write ``obj`` atomically as strict JSON (no NaN/Infinity; sorted keys); return path."""
        with self.open_atomic(name, "w") as stream:
            try:
                json.dump(obj, stream, indent=2, sort_keys=True, allow_nan=False)
            except (TypeError, ValueError) as error:
                raise type(error)(f"{self.file(name)}: cannot write as JSON: {error}") from error
            stream.write("\n")
        return self.file(name)

    def read_json(self, name: str) -> Any:
        """Read JSON file ``name``; a missing or malformed file raises naming it."""
        missing = f"no such file in artifact {self.stage} {self.key}"
        return read_document(self.file(name), "json", missing=missing, mapping=False)

    def write_config(self, config: Mapping[str, Any], upstream: Mapping[str, str]) -> Path:
        """Write ``config.yaml``: the resolved stage config, with its stage, key and upstream."""
        document = {
            "stage": self.stage,
            "key": self.key,
            "upstream": dict(upstream),
            "config": to_plain(config, f"{self.stage} config"),
        }
        return self.write_text(CONFIG_NAME, yaml.safe_dump(document, sort_keys=False))

    def read_config(self) -> dict[str, Any]:
        """Read ``config.yaml`` back as ``{stage, key, upstream, config}``."""
        path = self.file(CONFIG_NAME)
        missing = f"no such file in artifact {self.stage} {self.key}"
        document = read_document(path, "yaml", missing=missing)
        if not {"stage", "key", "upstream", "config"} <= set(document):
            raise ValueError(f"{path}: expected a mapping with stage, key, upstream and config")
        return document

    def files(self) -> list[str]:
        """Every regular file of the artifact, as sorted POSIX paths (not DONE, not temp files)."""
        if not self.path.is_dir():
            return []
        return sorted(
            file.relative_to(self.path).as_posix()
            for file in self.path.rglob("*")
            if file.is_file() and not is_temp_name(file.name) and file.name != MANIFEST_NAME
        )

    def remove_temp_files(self) -> list[str]:
        """Delete temp files left by writers that were killed; return their relative paths."""
        if not self.path.is_dir():
            return []
        removed = []
        for file in sorted(self.path.rglob("*")):
            if file.is_file() and is_temp_name(file.name):
                file.unlink()
                removed.append(file.relative_to(self.path).as_posix())
        return removed

    def mark_done(self, files: Iterable[str] | None = None) -> Path:
        """Write the DONE manifest (sizes and SHA-256 of ``files``, default: all files), last.

        ``config.yaml`` is always listed when present. A listed file that does not exist raises
        ``FileNotFoundError`` and nothing is marked.
        """
        names = self.files() if files is None else [str(PurePosixPath(n)) for n in files]
        if (self.path / CONFIG_NAME).is_file() and CONFIG_NAME not in names:
            names.append(CONFIG_NAME)
        entries = {}
        for name in sorted(set(names)):
            path = self.file(name)
            if name == MANIFEST_NAME or not path.is_file():
                raise FileNotFoundError(f"mark_done: {path} is not an artifact file")
            entries[name] = {"size": path.stat().st_size, "sha256": sha256_file(path)}
        manifest = {
            "schema": MANIFEST_SCHEMA,
            "stage": self.stage,
            "key": self.key,
            "completed_at": datetime.now(timezone.utc).isoformat(),
            "files": entries,
        }
        text = json.dumps(manifest, indent=2, sort_keys=True) + "\n"
        with atomic_write(self.path / MANIFEST_NAME, "w") as stream:
            stream.write(text)
        return self.path / MANIFEST_NAME

    # --- checkpoints --------------------------------------------------------------------------

    def checkpoint_path(self, step: int) -> Path:
        """Where the checkpoint of ``step`` goes: ``checkpoints/step=<8 digits>.ckpt``."""
        if isinstance(step, bool) or not isinstance(step, int) or step < 0:
            raise ValueError(f"step: expected an int >= 0, got {step!r}")
        return self.checkpoint_dir / f"step={step:08d}{CHECKPOINT_SUFFIX}"

    def last_checkpoint(self) -> Path | None:
        """``checkpoints/last.ckpt`` if present, else the ``*step=N*.ckpt`` with the largest N
        in ``checkpoints/``, else a ``last.ckpt`` at the artifact's top level (the ``vae``
        stage keeps ``last.ckpt``/``best.ckpt`` there, beside its metrics)."""
        top = self.path / LAST_CHECKPOINT
        if not self.checkpoint_dir.is_dir():
            return top if top.is_file() else None
        last = self.checkpoint_dir / LAST_CHECKPOINT
        if last.is_file():
            return last
        steps = []
        for file in self.checkpoint_dir.iterdir():
            match = _STEP_PATTERN.search(file.name)
            if (
                match
                and file.suffix == CHECKPOINT_SUFFIX
                and file.is_file()
                and not is_temp_name(file.name)
            ):
                steps.append((int(match.group(1)), file.name, file))
        if steps:
            return max(steps)[2]
        return top if top.is_file() else None

    def delete(self) -> None:
        """Remove the folder: renamed to a hidden ``.trash-<key>-<random>`` beside it first, so an
        interrupted delete never leaves a half-deleted artifact under the key. Hold the lock."""
        if not self.path.exists():
            return
        trash = self.path.parent / f".trash-{self.key}-{secrets.token_hex(4)}"
        self.path.rename(trash)
        shutil.rmtree(trash)
