"""The results ledger: one small plain-text record per finished stage run, under ``reports/``.

A record is written by the stage run it describes (:func:`write_record`, called by
:func:`meva.pipeline.run` when ``ledger_dir`` is set; ``python src/report.py run_missing=true``
sets it), never by hand and never edited. It lives at
``<ledger>/<stage>/<key>/<run id>.json`` (run id: ``<finished, UTC>-<8 hex of the record's
SHA-256>``), so records from different sessions are different files and merge without conflict.
It holds the stage, key and upstream keys, the resolved stage config, ``metrics.json``, the
provenance (commit, CPU class, precision, threads, torch version, wall time), the source
fingerprint (:mod:`meva.report.staleness`), and for ``eval`` the protocol cards of
``per_sequence.json`` and the figure arrays its run was asked for (``ledger_arrays``,
:mod:`meva.report.figure_arrays`: only the runs and test sets a figure draws, so most records
hold none), each exact but compact (:func:`_encode_array`). No record holds an absolute path
(:func:`check_no_paths`). Checkpoints are never recorded.

A verification of a record (:mod:`meva.report.verify`) is its own file beside it,
``<run id>.verify.<verification id>.json``. :class:`Ledger` reads them back for the report.
"""

from __future__ import annotations

import base64
import hashlib
import json
import math
import os
import re
import zlib
from collections.abc import Iterable, Iterator, Mapping, Sequence
from dataclasses import dataclass
from datetime import datetime, timezone
from pathlib import Path
from typing import Any

import numpy as np

from meva.report.figure_arrays import FIGURE_ARRAYS, longest_sequence, requested_arrays
from meva.report.staleness import SourceTree, changed_files
from meva.store import Artifact
from meva.store.artifact import METRICS_NAME, PROVENANCE_NAME
from meva.store.atomic import atomic_write

__all__ = ["LEDGER_DIR", "RECORD_SCHEMA", "Ledger", "LedgerRecord", "check_no_paths",
           "cpu_class", "record_provenance", "write_record", "write_verification"]  # fmt: skip

LEDGER_DIR = "ledger"  # under the report's out_dir (reports/ledger/)
RECORD_SCHEMA = 2  # 2: arrays compact (_encode_array), only those requested
_ENCODING = "base64(zlib(byte planes))"
_RECORD = re.compile(r"^(\d{8}T\d{6}Z-[0-9a-f]{8})\.json$")
_VERIFY = re.compile(r"^(\d{8}T\d{6}Z-[0-9a-f]{8})\.verify\.(\d{8}T\d{6}Z-[0-9a-f]{8})\.json$")
_PER_SEQUENCE = "per_sequence.json"
_WINDOWS_DRIVE = re.compile(r"^[A-Za-z]:[\\/]")


def cpu_class(platform: Mapping[str, Any]) -> str:
    """The CPU class of a provenance ``platform`` block: architecture, the ISA torch dispatches
    to, and native bf16 (``x86_64 AVX512 bf16``); runs of one class compute the same floats."""
    parts = [str(platform.get("machine", "?")), str(platform.get("cpu_capability", "unknown"))]
    if platform.get("cpu_bf16"):
        parts.append("bf16")
    return " ".join(parts)


def record_provenance(stored: Mapping[str, Any]) -> dict[str, Any]:
    """The record's provenance, from the artifact's ``provenance.json`` (no host, no paths)."""
    platform = stored.get("platform", {})
    git = stored.get("git", {})
    packages = stored.get("packages", {})
    return {
        "commit": git.get("commit", "unknown"), "dirty": git.get("dirty"),
        "cpu_class": cpu_class(platform), "cpu_count": platform.get("cpu_count"),
        "system": platform.get("system"), "precision": stored.get("precision"),
        "threads": platform.get("torch_threads"), "torch": packages.get("torch"),
        "python": stored.get("python"), "packages": packages,
        "started_at": stored.get("started_at"), "finished_at": stored.get("finished_at"),
        "wall_time_s": stored.get("wall_time_s"), "resumed": stored.get("resumed"),
        "data": stored.get("data", {}),
    }  # fmt: skip


def _encode_array(array: np.ndarray) -> dict[str, Any]:
    """``{dtype, shape, encoding, data}``: ``data`` is the base64 text of the zlib-compressed
    little-endian bytes, regrouped into byte planes (every value's first byte, then every second
    byte, ...), which compress better than the values in order (for float32 joints, 77 % of the
    raw bytes against 93 %). Exact for every dtype, NaN payloads included."""
    shape = list(array.shape)
    flat = np.ascontiguousarray(array.ravel(), dtype=array.dtype.newbyteorder("<"))
    planes = flat.view(np.uint8).reshape(-1, flat.itemsize).T.tobytes()
    data = base64.b64encode(zlib.compress(planes, 9)).decode("ascii")
    return {"dtype": flat.dtype.str, "shape": shape, "encoding": _ENCODING, "data": data}


def _decode_array(entry: Mapping[str, Any]) -> np.ndarray:
    """The array of an :func:`_encode_array` entry (or of a schema-1 one: values as JSON)."""
    dtype = np.dtype(entry["dtype"])
    if entry.get("encoding") == _ENCODING:
        planes = np.frombuffer(zlib.decompress(base64.b64decode(entry["data"])), np.uint8)
        flat = planes.reshape(dtype.itemsize, -1).T.copy().view(dtype)
        return flat.reshape(entry["shape"])
    if "encoding" in entry:
        raise ValueError(f"unknown array encoding {entry['encoding']!r}; known: {_ENCODING!r}")
    data = json.loads(entry["data"]) if isinstance(entry["data"], str) else entry["data"]
    if dtype.kind == "f":
        data = [math.nan if v is None else v for v in data]
    return np.asarray(data, dtype=dtype).reshape(entry["shape"])


def _drawn(arrays: Mapping[str, np.ndarray], parts: Sequence[str]) -> list[str]:
    """The keys a figure can draw from: per test set, the arrays ``parts`` of the sequence
    :func:`~meva.report.figure_arrays.longest_sequence` picks among those that have them all."""
    by_set: dict[str, dict[str, dict[str, np.ndarray]]] = {}
    for key, array in arrays.items():
        test_set, _, rest = key.partition("/")
        sequence, _, part = rest.rpartition("/")
        if part in parts and sequence:
            by_set.setdefault(test_set, {}).setdefault(sequence, {})[part] = array
    keys = []
    for test_set, sequences in sorted(by_set.items()):
        whole = {s: a[parts[0]] for s, a in sequences.items() if set(a) == set(parts)}
        if whole:
            drawn = longest_sequence(whole)
            keys += [f"{test_set}/{drawn}/{p}" for p in parts]
    return sorted(keys)


def _figure_arrays(artifact: Artifact, wanted: Mapping[str, Sequence[str]]) -> dict[str, Any]:
    """Per figure file of ``wanted`` the artifact has, the arrays a figure draws (see
    :func:`_drawn`) of the test sets ``wanted`` names for it."""
    out: dict[str, dict[str, Any]] = {}
    for name, test_sets in wanted.items():
        path = artifact.file(name)
        if not path.is_file():
            continue
        with np.load(path, allow_pickle=False) as data:
            arrays = {k: np.asarray(data[k]) for k in data.files
                      if k.partition("/")[0] in test_sets}  # fmt: skip
        out[name] = {k: _encode_array(arrays[k]) for k in _drawn(arrays, FIGURE_ARRAYS[name])}
    return out


def _cards(artifact: Artifact) -> dict[str, str]:
    """Each test set's protocol card of ``per_sequence.json`` (older eval artifacts' cards)."""
    if not artifact.file(_PER_SEQUENCE).is_file():
        return {}
    per_sequence = artifact.read_json(_PER_SEQUENCE)
    if not isinstance(per_sequence, dict):
        return {}
    return {str(name): entry["card"] for name, entry in sorted(per_sequence.items())
            if isinstance(entry, dict) and isinstance(entry.get("card"), str)}  # fmt: skip


def _is_machine_path(text: str) -> bool:
    return os.path.isabs(text) or text.startswith("~") or bool(_WINDOWS_DRIVE.match(text))


def check_no_paths(obj: Any, where: str = "record") -> None:
    """Raise ``ValueError`` naming the first value (or mapping key) that is an absolute path."""
    if isinstance(obj, str):
        if _is_machine_path(obj):
            raise ValueError(f"{where}: {obj!r} is a machine path; a ledger record holds none")
    elif isinstance(obj, Mapping):
        for key, value in obj.items():
            check_no_paths(str(key), f"{where} (a key)")
            check_no_paths(value, f"{where}.{key}")
    elif isinstance(obj, list | tuple):
        for i, value in enumerate(obj):
            check_no_paths(value, f"{where}[{i}]")


def _dumps(record: Mapping[str, Any]) -> str:
    """JSON, one field a line (each array's data is one string: diffs and merges stay small)."""
    return json.dumps(record, indent=1, ensure_ascii=False) + "\n"


def _stamp(iso: str | None) -> str:
    stamp = datetime.fromisoformat(iso) if iso else datetime.now(timezone.utc)
    return stamp.astimezone(timezone.utc).strftime("%Y%m%dT%H%M%SZ")


def _write_new(path: Path, text: str) -> Path:
    if path.exists():
        raise FileExistsError(f"{path}: a ledger file is never rewritten")
    path.parent.mkdir(parents=True, exist_ok=True)
    with atomic_write(path, "w") as stream:
        stream.write(text)
    return path


def write_record(
    ledger_dir: Path, artifact: Artifact, source: Mapping[str, str], requests: Iterable[str] = ()
) -> Path:
    """Record the done ``artifact`` (just computed by this process) with the ``source``
    fingerprint taken when its stage started; returns the new file. ``requests``: the run's
    ``ledger_arrays`` (:func:`~meva.report.figure_arrays.requested_arrays`); an eval record
    holds the figure arrays of its own key's entries, and lists them in ``arrays_requested``.

    Raises ``ValueError`` naming the field when a value is an absolute path (nothing written).
    """
    document = artifact.read_config()
    stored = artifact.read_json(PROVENANCE_NAME)
    record: dict[str, Any] = {
        "schema": RECORD_SCHEMA, "stage": artifact.stage, "key": artifact.key,
        "upstream": document["upstream"], "provenance": record_provenance(stored),
        "source": dict(sorted(source.items())), "config": document["config"],
        "metrics": artifact.read_json(METRICS_NAME),
    }  # fmt: skip
    if artifact.stage == "eval":
        wanted = requested_arrays(requests, artifact.key)
        record["cards"] = _cards(artifact)
        record["arrays_requested"] = {name: list(sets) for name, sets in wanted.items()}
        record["arrays"] = _figure_arrays(artifact, wanted)
    check_no_paths(record, f"ledger record of {artifact.stage} {artifact.key}")
    text = _dumps(record)
    run_id = f"{_stamp(stored.get('finished_at'))}-{hashlib.sha256(text.encode()).hexdigest()[:8]}"
    return _write_new(Path(ledger_dir) / artifact.stage / artifact.key / f"{run_id}.json", text)


def write_verification(ledger_dir: Path, record: LedgerRecord, outcome: Mapping[str, Any]) -> Path:
    """Write a verification ``outcome`` of ``record`` as its own file beside it."""
    check_no_paths(outcome, f"verification of {record.stage} {record.key}")
    text = json.dumps({"schema": RECORD_SCHEMA, "record": record.run_id, **outcome}, indent=1,
                      ensure_ascii=False) + "\n"  # fmt: skip
    digest = hashlib.sha256(text.encode()).hexdigest()[:8]
    name = f"{record.run_id}.verify.{_stamp(outcome.get('verified_at'))}-{digest}.json"
    return _write_new(Path(ledger_dir) / record.stage / record.key / name, text)


@dataclass(frozen=True)
class LedgerRecord:
    """One record file, parsed."""

    path: Path
    data: Mapping[str, Any]

    @property
    def run_id(self) -> str:
        return self.path.name.removesuffix(".json")

    @property
    def stage(self) -> str:
        return str(self.data["stage"])

    @property
    def key(self) -> str:
        return str(self.data["key"])

    @property
    def metrics(self) -> dict[str, Any]:
        return dict(self.data["metrics"])

    @property
    def provenance(self) -> dict[str, Any]:
        return dict(self.data.get("provenance", {}))

    @property
    def source(self) -> dict[str, str]:
        return dict(self.data.get("source", {}))

    @property
    def cards(self) -> dict[str, str]:
        return dict(self.data.get("cards", {}))

    def read_config(self) -> dict[str, Any]:
        """``{stage, key, upstream, config}``, as the artifact's ``config.yaml``."""
        return {k: self.data[k] for k in ("stage", "key", "upstream", "config")}

    def arrays(self, name: str) -> dict[str, np.ndarray] | None:
        """The recorded arrays of figure file ``name``, or None when none were (not requested,
        or the artifact had no such file)."""
        entries = self.data.get("arrays", {}).get(name)
        return None if entries is None else {k: _decode_array(e) for k, e in entries.items()}

    def holds_arrays(self, name: str, test_set: str) -> bool:
        """Whether the run was asked to record figure file ``name``'s arrays of ``test_set``
        (then :meth:`arrays` has them, unless its artifact had no such file). A schema-1 record
        holds every test set of every figure file its artifact had."""
        requested = self.data.get("arrays_requested")
        if requested is None:
            return "arrays" in self.data
        return test_set in requested.get(name, ())


class Ledger:
    """The records under one ledger folder, read on demand (the report's second source).

    ``src``: the source tree staleness is judged against (default: this checkout's ``src/``).
    """

    def __init__(self, root: Path, src: Path | None = None) -> None:
        self.root = Path(root)
        self.tree = SourceTree(src)
        self._records: dict[tuple[str, str], list[LedgerRecord]] = {}

    def _folder(self, stage: str, key: str) -> Path:
        return self.root / stage / key

    def records(self, stage: str, key: str) -> list[LedgerRecord]:
        """Every record of ``(stage, key)``, oldest first (a key recomputed has several)."""
        if (stage, key) not in self._records:
            folder = self._folder(stage, key)
            names = sorted(p.name for p in folder.iterdir()) if folder.is_dir() else []
            found = []
            for name in names:
                if _RECORD.match(name):
                    path = folder / name
                    found.append(LedgerRecord(path, json.loads(path.read_text(encoding="utf-8"))))
            self._records[(stage, key)] = found
        return self._records[(stage, key)]

    def latest(self, stage: str, key: str) -> LedgerRecord | None:
        """The newest record of ``(stage, key)``, or None."""
        found = self.records(stage, key)
        return found[-1] if found else None

    def verifications(self, record: LedgerRecord) -> list[dict[str, Any]]:
        """The verification outcomes of ``record``, oldest first."""
        folder = record.path.parent
        names = sorted(p.name for p in folder.iterdir())
        return [json.loads((folder / n).read_text(encoding="utf-8")) for n in names
                if (m := _VERIFY.match(n)) and m.group(1) == record.run_id]  # fmt: skip

    def __iter__(self) -> Iterator[LedgerRecord]:
        """Every record (latest of each key), by stage and key."""
        if not self.root.is_dir():
            return
        for stage in sorted(p for p in self.root.iterdir() if p.is_dir()):
            for key in sorted(p.name for p in stage.iterdir() if p.is_dir()):
                record = self.latest(stage.name, key)
                if record is not None:
                    yield record

    def find(self, key: str) -> LedgerRecord | None:
        """The latest record of ``key`` (its stage is the key's prefix), or None."""
        stage = key.rsplit("-", 1)[0]
        return self.latest(stage, key) if stage else None

    def stale(self, stages: Sequence[tuple[str, str]]) -> tuple[str, ...]:
        """The source files changed since the latest records of these ``(stage, key)`` ran."""
        changed: dict[str, None] = {}
        for stage, key in stages:
            record = self.latest(stage, key)
            if record is not None:
                changed.update(dict.fromkeys(changed_files(record.source, self.tree)))
        return tuple(sorted(changed))

    def not_reproduced(self, stages: Sequence[tuple[str, str]]) -> tuple[str, ...]:
        """One line per failed verification of the latest records of these ``(stage, key)``."""
        lines = []
        for stage, key in stages:
            record = self.latest(stage, key)
            if record is None:
                continue
            for outcome in self.verifications(record):
                if outcome.get("outcome") != "reproduced":
                    why = outcome.get("summary", "see its verification file")
                    lines.append(f"{stage} {key} did not reproduce ({why})")
        return tuple(lines)
