"""run_stage: reuse a done artifact, refuse a broken one, resume a partial one, force recomputes."""

from __future__ import annotations

import hashlib
import json
import logging

import pytest
import yaml

from meva.store import (
    BrokenArtifactError,
    ConfigMismatchError,
    Outcome,
    RunStore,
    Status,
    run_stage,
    stage_key,
)

CONFIG = {"vae": {"lr": 0.001, "latent": 32}, "seed": 0}
UPSTREAM = {"motion": "motion-0123456789abcdef"}
KEY = stage_key("vae", CONFIG, UPSTREAM)


class CountingStage:
    """A stage that writes a model file and a checkpoint, and records how it was called."""

    def __init__(self, metric: float = 12.5, fail: bool = False) -> None:
        self.calls: list[bool] = []
        self.metric = metric
        self.fail = fail
        self.seen_checkpoint = None

    def __call__(self, artifact, resume):
        self.calls.append(resume)
        self.seen_checkpoint = artifact.last_checkpoint()
        artifact.write_bytes(artifact.checkpoint_path(len(self.calls)), b"ckpt")
        if self.fail:
            raise RuntimeError("training crashed")
        artifact.write_bytes("model.bin", f"weights {self.metric}".encode())
        return {"rec_err_mm": self.metric}


def _run(store, fn, **options):
    return run_stage(store, "vae", KEY, CONFIG, fn, upstream=UPSTREAM, **options)


def test_first_run_computes_and_writes_config_metrics_provenance_and_manifest(tmp_path):
    store, fn = RunStore(tmp_path / "runs"), CountingStage()
    result = _run(store, fn, data_fingerprints={"motion/synthetic": "seed=0"})
    assert fn.calls == [False] and result.outcome is Outcome.COMPUTED
    assert result.metrics == {"rec_err_mm": 12.5} and result.key == KEY
    artifact = result.artifact
    assert artifact.status is Status.DONE
    assert artifact.files() == [
        "checkpoints/step=00000001.ckpt",
        "config.yaml",
        "metrics.json",
        "model.bin",
        "provenance.json",
    ]
    config = yaml.safe_load(artifact.file("config.yaml").read_text())
    assert config == {"stage": "vae", "key": KEY, "upstream": UPSTREAM, "config": CONFIG}
    provenance = artifact.read_json("provenance.json")
    assert provenance["data"] == {"motion/synthetic": "seed=0"}
    assert provenance["upstream"] == UPSTREAM and provenance["resumed"] is False
    assert provenance["wall_time_s"] >= 0 and provenance["packages"]["omegaconf"]
    manifest = json.loads(artifact.file("metrics.json").with_name("DONE").read_text())
    model_hash = hashlib.sha256(b"weights 12.5").hexdigest()
    assert manifest["files"]["model.bin"] == {"size": 12, "sha256": model_hash}
    assert sorted(manifest["files"]) == artifact.files()


def test_done_artifact_is_reused_without_calling_fn(tmp_path, caplog):
    store, fn = RunStore(tmp_path / "runs"), CountingStage()
    first = _run(store, fn)
    caplog.set_level(logging.INFO, logger="meva.store")
    again_fn = CountingStage(metric=99.0)
    again, third = _run(store, again_fn), _run(store, again_fn)
    assert fn.calls == [False] and again_fn.calls == []
    assert again.outcome is Outcome.REUSED and again.reused and third.reused
    assert again.metrics == first.metrics == {"rec_err_mm": 12.5}
    assert f"reusing vae {KEY}" in caplog.text


def test_half_deleted_artifact_is_broken_and_never_reused(tmp_path):
    store = RunStore(tmp_path / "runs")
    artifact = _run(store, CountingStage()).artifact
    artifact.file("model.bin").unlink()
    assert artifact.status is Status.BROKEN
    fn = CountingStage()
    with pytest.raises(BrokenArtifactError) as error:
        _run(store, fn)
    assert "model.bin: missing" in str(error.value)
    assert "pass force=true to recompute" in str(error.value)
    assert str(artifact.path) in str(error.value)
    assert fn.calls == [] and artifact.status is Status.BROKEN


def test_force_recomputes_done_and_broken_artifacts_leaving_no_old_files(tmp_path):
    store = RunStore(tmp_path / "runs")
    first = _run(store, CountingStage(metric=1.0)).artifact
    first.write_text("logs/stale.log", "from an older run")  # extra file: not in the manifest
    fn = CountingStage(metric=2.0)
    result = _run(store, fn, force=True)
    assert fn.calls == [False] and result.outcome is Outcome.RECOMPUTED
    assert result.metrics == {"rec_err_mm": 2.0}
    assert not result.artifact.file("logs/stale.log").exists()
    result.artifact.file("model.bin").write_bytes(b"tampered")
    fixed = _run(store, CountingStage(metric=3.0), force=True)
    assert fixed.artifact.status is Status.DONE and fixed.metrics == {"rec_err_mm": 3.0}
    assert sorted(p.name for p in (tmp_path / "runs" / "vae").iterdir()) == [KEY, f"{KEY}.lock"]


def test_partial_artifact_resumes_from_its_last_checkpoint(tmp_path):
    store = RunStore(tmp_path / "runs")
    crashing = CountingStage(fail=True)
    with pytest.raises(RuntimeError, match="training crashed"):
        _run(store, crashing)
    artifact = store.artifact("vae", KEY)
    assert artifact.status is Status.PARTIAL
    artifact.write_bytes("checkpoints/.step=00000002.ckpt.0a1b.tmp", b"half")  # killed writer
    fn = CountingStage()
    result = _run(store, fn)
    assert fn.calls == [True] and result.outcome is Outcome.RESUMED
    assert fn.seen_checkpoint == artifact.checkpoint_path(1)
    assert result.artifact.read_json("provenance.json")["resumed"] is True
    assert ".step=00000002.ckpt.0a1b.tmp" not in {p.name for p in artifact.checkpoint_dir.iterdir()}


def test_partial_artifact_without_config_starts_afresh(tmp_path):
    store = RunStore(tmp_path / "runs")
    artifact = store.artifact("vae", KEY)
    artifact.write_bytes("checkpoints/step=00000005.ckpt", b"orphan")
    fn = CountingStage()
    result = _run(store, fn)
    assert fn.calls == [False] and fn.seen_checkpoint is None
    assert result.outcome is Outcome.COMPUTED


def test_stored_config_disagreeing_with_the_request_is_an_error(tmp_path):
    store = RunStore(tmp_path / "runs")
    with pytest.raises(RuntimeError):
        _run(store, CountingStage(fail=True))
    artifact = store.artifact("vae", KEY)
    text = artifact.file("config.yaml").read_text().replace("latent: 32", "latent: 64")
    artifact.write_text("config.yaml", text)
    fn = CountingStage()
    with pytest.raises(ConfigMismatchError, match=r"config\.vae\.latent: stored 64, asked for 32"):
        _run(store, fn)
    assert fn.calls == []
    artifact.mark_done()  # as if a colliding key had produced a complete artifact
    with pytest.raises(ConfigMismatchError, match=r"hash collision, an edited config\.yaml"):
        _run(store, fn)
    assert fn.calls == []


def test_key_that_does_not_match_config_and_upstream_is_rejected(tmp_path):
    store = RunStore(tmp_path / "runs")
    without_upstream = stage_key("vae", CONFIG, {})
    with pytest.raises(ValueError, match=f"that is '{without_upstream}'"):
        run_stage(store, "vae", KEY, CONFIG, CountingStage(), upstream={})
    with pytest.raises(ValueError, match="is not the key of this vae config"):
        run_stage(store, "vae", KEY, {**CONFIG, "seed": 1}, CountingStage(), upstream=UPSTREAM)


def test_stage_returning_no_mapping_leaves_the_artifact_partial(tmp_path):
    store = RunStore(tmp_path / "runs")
    with pytest.raises(TypeError, match="expected a metrics mapping, got list"):
        _run(store, lambda artifact, resume: [1, 2])
    assert store.artifact("vae", KEY).status is Status.PARTIAL
    assert [a.key for a in store.artifacts()] == [KEY]
    assert store.artifacts("video") == []


def test_config_yaml_round_trip_of_awkward_values_still_matches_on_reuse(tmp_path):
    config = {
        "tiny": 1e-20, "huge": 1e20, "inf": float("inf"), "int_float": 3.0, "big": 2**70,
        "yes": "yes", "numeric_text": "1.0", "none": None, "nested": [[1, 2.5], {"x": "ü"}],
    }  # fmt: skip
    key = stage_key("eval", config, {"video": "video-0123456789abcdef"})
    store, fn = RunStore(tmp_path / "runs"), CountingStage()
    for _ in range(2):
        result = run_stage(
            store, "eval", key, config, fn, upstream={"video": "video-0123456789abcdef"}
        )
    assert fn.calls == [False] and result.reused
    assert result.artifact.read_config()["config"] == config
