"""Provenance: file fingerprints, git state, package versions, no machine paths or host name."""

from __future__ import annotations

import hashlib
import importlib.metadata
import json
import shutil
import socket
import subprocess
from datetime import datetime, timezone

import pytest

from meva.store import collect_provenance, fingerprint_file, fingerprint_files
from meva.store.provenance import PROJECT_ROOT


def test_fingerprint_file_is_the_sha256_of_the_bytes_across_chunks(tmp_path):
    data = bytes(range(256)) * 10_000  # 2.4 MiB: several 1 MiB chunks
    path = tmp_path / "clip.bvh"
    path.write_bytes(data)
    assert fingerprint_file(path) == "sha256:" + hashlib.sha256(data).hexdigest()
    with pytest.raises(FileNotFoundError, match=r"absent\.bvh is not an existing file"):
        fingerprint_file(tmp_path / "absent.bvh")


def test_fingerprint_files_keys_are_relative_and_machine_free(tmp_path):
    (tmp_path / "cmu" / "01").mkdir(parents=True)
    (tmp_path / "cmu" / "01" / "01_01.bvh").write_bytes(b"a")
    (tmp_path / "cmu" / "map.json").write_bytes(b"b")
    prints = fingerprint_files([tmp_path / "cmu"])
    assert prints == {
        "01/01_01.bvh": "sha256:" + hashlib.sha256(b"a").hexdigest(),
        "map.json": "sha256:" + hashlib.sha256(b"b").hexdigest(),
    }
    assert fingerprint_files([tmp_path / "cmu"], base=tmp_path) == {
        f"cmu/{name}": value for name, value in prints.items()
    }
    with pytest.raises(ValueError, match="is outside base"):
        fingerprint_files([tmp_path / "cmu"], base=tmp_path / "cmu" / "01")


def test_provenance_records_versions_timings_data_and_no_host_or_paths(tmp_path):
    start = datetime(2024, 5, 1, 12, 0, tzinfo=timezone.utc)
    record = collect_provenance(
        {"motion": "synthetic:seed=0"},
        started_at=start,
        finished_at=start.replace(minute=5),
        wall_time_s=300.0,
    )
    assert record["packages"]["torch"] == importlib.metadata.version("torch")
    assert record["packages"]["omegaconf"] == importlib.metadata.version("omegaconf")
    assert record["data"] == {"motion": "synthetic:seed=0"}
    assert record["started_at"] == "2024-05-01T12:00:00+00:00" and record["wall_time_s"] == 300
    text = json.dumps(record)
    assert str(PROJECT_ROOT) not in text and str(tmp_path) not in text
    hostname = socket.gethostname()
    if len(hostname) >= 6:
        assert hostname not in text


@pytest.mark.skipif(shutil.which("git") is None, reason="git is not installed")
def test_git_commit_is_the_checkout_head_or_unknown_outside_a_checkout(tmp_path):
    head = subprocess.run(
        ["git", "rev-parse", "HEAD"], cwd=PROJECT_ROOT, capture_output=True, text=True
    )
    record = collect_provenance({})
    if head.returncode == 0:
        assert record["git"]["commit"] == head.stdout.strip()
        assert isinstance(record["git"]["dirty"], bool)
    else:
        assert record["git"] == {"commit": "unknown", "dirty": None}
    assert collect_provenance({}, project_root=tmp_path)["git"] == {
        "commit": "unknown",
        "dirty": None,
    }


def test_provenance_rejects_absolute_data_names_and_naive_times():
    with pytest.raises(ValueError, match="is an absolute path"):
        collect_provenance({"/data/amass/CMU.npz": "sha256:00"})
    with pytest.raises(ValueError, match="timezone-aware"):
        collect_provenance({}, started_at=datetime(2024, 5, 1))
    with pytest.raises(TypeError, match="expected str → str"):
        collect_provenance({"seed": 0})
