"""Artifacts: atomic writes, the DONE manifest, status and verification, checkpoint lookup."""

from __future__ import annotations

import hashlib
import json
import os

import pytest

from meva.store import Artifact, RunStore, Status, atomic_write
from meva.store.atomic import is_temp_name

KEY = "vae-0123456789abcdef"


@pytest.fixture
def artifact(tmp_path) -> Artifact:
    return RunStore(tmp_path / "runs").artifact("vae", KEY)


def _temp_files(folder) -> list[str]:
    return [name for name in os.listdir(folder) if is_temp_name(name)]


def test_artifact_path_is_root_stage_key_and_rejects_unsafe_names(tmp_path, artifact):
    assert artifact.path == tmp_path / "runs" / "vae" / KEY
    assert artifact.checkpoint_dir == artifact.path / "checkpoints"
    with pytest.raises(ValueError, match="key: expected a stage key"):
        Artifact(tmp_path, "vae", "../outside")
    for bad in ("../x.json", "/abs/model.bin", "a/../../b", "", "a\\b"):
        with pytest.raises(ValueError, match="relative path inside the artifact"):
            artifact.write_text(bad, "no")
    with pytest.raises(ValueError, match="written by mark_done"):
        artifact.write_text("DONE", "{}")


def test_json_writer_that_raises_midway_leaves_no_partial_file(artifact):
    with pytest.raises(TypeError, match=r"metrics\.json: cannot write as JSON"):
        artifact.write_json("metrics.json", {"a": list(range(1000)), "z": object()})
    assert not artifact.file("metrics.json").exists()
    assert _temp_files(artifact.path) == []
    artifact.write_json("metrics.json", {"mpjpe": 71.5})
    with pytest.raises(ValueError, match="cannot write as JSON"):
        artifact.write_json("metrics.json", {"a": [1.0] * 1000, "nan": float("nan")})
    assert artifact.read_json("metrics.json") == {"mpjpe": 71.5}
    assert _temp_files(artifact.path) == []


def test_target_keeps_its_old_content_while_and_after_a_failed_write(tmp_path):
    target = tmp_path / "model.bin"
    target.write_bytes(b"old")
    with pytest.raises(RuntimeError, match="killed mid-write"), atomic_write(target) as stream:
        stream.write(b"new" * 10_000)
        stream.flush()
        assert target.read_bytes() == b"old"  # the new bytes go to a temp file beside it
        assert len(_temp_files(tmp_path)) == 1
        raise RuntimeError("killed mid-write")
    assert target.read_bytes() == b"old"
    assert _temp_files(tmp_path) == []
    with atomic_write(target) as stream:
        stream.write(b"new")
    assert target.read_bytes() == b"new" and _temp_files(tmp_path) == []


def test_status_goes_missing_partial_done_and_manifest_lists_sizes_and_hashes(artifact):
    assert artifact.status is Status.MISSING
    artifact.write_bytes("model.bin", b"\x00\x01weights")
    artifact.write_text("logs/train.log", "step 1\n")
    assert artifact.status is Status.PARTIAL
    artifact.mark_done()
    assert artifact.status is Status.DONE and artifact.verify() == []
    manifest = json.loads((artifact.path / "DONE").read_text())
    assert manifest["stage"] == "vae" and manifest["key"] == KEY
    assert manifest["files"] == {
        "logs/train.log": {"size": 7, "sha256": hashlib.sha256(b"step 1\n").hexdigest()},
        "model.bin": {"size": 9, "sha256": hashlib.sha256(b"\x00\x01weights").hexdigest()},
    }


def test_verify_names_each_missing_or_changed_file(artifact):
    for name in ("a.bin", "b.bin", "c.bin", "d.bin"):
        artifact.write_bytes(name, b"1234")
    artifact.mark_done()
    artifact.file("a.bin").unlink()
    artifact.file("b.bin").write_bytes(b"12345")
    artifact.file("c.bin").write_bytes(b"abcd")
    assert artifact.verify() == [
        "a.bin: missing",
        "b.bin: size changed (manifest 4 bytes, found 5)",
        "c.bin: content changed (SHA-256 differs from the manifest)",
    ]
    assert artifact.status is Status.BROKEN
    for bad_manifest in ("{trunc", '{"files": {"a.bin": {"size": 4}}}', '{"files": [1]}'):
        (artifact.path / "DONE").write_text(bad_manifest)
        assert artifact.verify()[0].startswith("DONE manifest is unreadable")
        assert artifact.status is Status.BROKEN


def test_manifest_copied_from_another_key_is_broken(tmp_path, artifact):
    artifact.write_bytes("model.bin", b"w")
    artifact.mark_done()
    other = RunStore(tmp_path / "runs").artifact("vae", "vae-fedcba9876543210")
    artifact.path.rename(other.path)
    assert other.status is Status.BROKEN
    assert "belongs to vae vae-0123456789abcdef" in other.verify()[0]


def test_mark_done_with_a_missing_file_marks_nothing(artifact):
    artifact.write_bytes("model.bin", b"w")
    with pytest.raises(FileNotFoundError, match=r"absent\.bin is not an artifact file"):
        artifact.mark_done(files=["model.bin", "absent.bin"])
    assert artifact.status is Status.PARTIAL


def test_last_checkpoint_prefers_last_ckpt_then_the_largest_step(artifact):
    assert artifact.last_checkpoint() is None
    artifact.path.mkdir(parents=True, exist_ok=True)
    (artifact.path / "last.ckpt").write_bytes(b"top")  # the vae stage's layout
    assert artifact.last_checkpoint() == artifact.path / "last.ckpt"
    folder = artifact.checkpoint_dir
    folder.mkdir(parents=True)
    for name in ("step=2.ckpt", "step=10.ckpt", "epoch=0-step=7.ckpt", "step=99.json"):
        (folder / name).write_bytes(b"x")
    (folder / ".step=500.ckpt.abc.tmp").write_bytes(b"half")  # a killed writer's temp file
    assert artifact.last_checkpoint() == folder / "step=10.ckpt"
    with artifact.open_atomic(artifact.checkpoint_path(11)) as stream:
        stream.write(b"y")
    assert artifact.last_checkpoint() == folder / "step=00000011.ckpt"
    (folder / "last.ckpt").write_bytes(b"z")
    assert artifact.last_checkpoint() == folder / "last.ckpt"
    assert artifact.remove_temp_files() == ["checkpoints/.step=500.ckpt.abc.tmp"]
    assert ".step=500.ckpt.abc.tmp" not in os.listdir(folder)


def test_read_json_and_read_config_name_the_bad_file(artifact):
    with pytest.raises(FileNotFoundError, match=r"metrics\.json: no such file"):
        artifact.read_json("metrics.json")
    artifact.write_text("metrics.json", "{not json")
    with pytest.raises(ValueError, match=r"metrics\.json: not valid JSON"):
        artifact.read_json("metrics.json")
    artifact.write_text("config.yaml", "just a string")
    with pytest.raises(ValueError, match=r"config\.yaml: expected a mapping"):
        artifact.read_config()
