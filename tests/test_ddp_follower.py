"""Plain DDP (``trainer=ddp``): the rank detection, the follower's plan (in-process, no training),
and one slow end-to-end run of ``python src/run.py`` with two CPU processes."""

from __future__ import annotations

import json
import logging
import os
import shutil
import subprocess
import sys
import threading
import time
from pathlib import Path
from typing import Any

import pytest
from hydra import compose, initialize_config_dir

from meva import pipeline
from meva.store import RunStore, run_stage
from meva.store.artifact import MANIFEST_NAME, Status
from meva.training.distributed import RANK_VARIABLES, follower_reason, wait_for_rank0

ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.parametrize(
    ("environ", "expected"),
    [
        ({}, None),
        ({"LOCAL_RANK": "0", "NODE_RANK": "0", "WORLD_SIZE": "2"}, None),  # Lightning's rank 0
        ({"LOCAL_RANK": "1", "NODE_RANK": "0", "WORLD_SIZE": "2"}, "LOCAL_RANK=1"),  # its child
        ({"RANK": "0", "LOCAL_RANK": "0", "GROUP_RANK": "0", "WORLD_SIZE": "4"}, None),  # torchrun
        ({"RANK": "1", "LOCAL_RANK": "1", "WORLD_SIZE": "4"}, "RANK=1"),
        ({"RANK": "2", "LOCAL_RANK": "0", "GROUP_RANK": "1"}, "RANK=2"),  # torchrun, 2nd node
        ({"NODE_RANK": "1"}, "NODE_RANK=1"),  # Lightning's launcher on the second node
        ({"SLURM_PROCID": "1", "SLURM_NTASKS": "2"}, "SLURM_PROCID=1"),  # srun, task 1
        ({"SLURM_PROCID": "0", "LOCAL_RANK": "1"}, "LOCAL_RANK=1"),  # Lightning in a 1-task job
        ({"SLURM_PROCID": "0", "SLURM_NTASKS": "1"}, None),
        ({"LOCAL_RANK": " "}, None),
    ],
)
def test_a_follower_is_a_process_with_a_positive_rank(
    environ: dict[str, str], expected: str | None
) -> None:
    assert follower_reason(environ) == expected


def test_a_rank_that_is_not_a_number_is_refused() -> None:
    with pytest.raises(ValueError, match=r"LOCAL_RANK='one': expected a process rank"):
        follower_reason({"LOCAL_RANK": "one"})


def test_waiting_for_rank0_returns_when_the_file_appears_and_fails_clearly(
    tmp_path: Path,
) -> None:
    target = tmp_path / "DONE"
    timer = threading.Timer(0.2, target.write_text, args=("x",))
    timer.start()
    started = time.monotonic()
    wait_for_rank0(target, "the vae artifact", leader_pid=os.getppid(), poll_s=0.05)
    assert 0.15 < time.monotonic() - started < 5
    missing = tmp_path / "never"
    with pytest.raises(TimeoutError, match=r"waited 0 s for rank 0 to write the video artifact"):
        wait_for_rank0(missing, "the video artifact", timeout_s=0.1, poll_s=0.05)
    with pytest.raises(RuntimeError, match=r"process 1 \(this follower's parent.*exited"):
        wait_for_rank0(missing, "the video artifact", leader_pid=1 if os.getppid() != 1 else 2)


# ----------------------------------------------------------------------------------------------
# The follower's plan, with hand-made artifacts and a recording stage function (no training)


@pytest.fixture
def follower(monkeypatch: pytest.MonkeyPatch) -> None:
    """This process looks like rank 1 of Lightning's launcher."""
    for name in RANK_VARIABLES:
        monkeypatch.delenv(name, raising=False)
    monkeypatch.setenv("LOCAL_RANK", "1")


def _cfg(root: Path, *overrides: str):
    with initialize_config_dir(str(ROOT / "conf"), version_base="1.3"):
        return compose("config", overrides=["experiment=ci", "trainer=ci", f"paths.root_dir={root}",
                                            *overrides])  # fmt: skip


def _finish(store: RunStore, plan: pipeline.StagePlan, metrics: dict[str, Any]) -> None:
    """Make ``plan``'s artifact done, as rank 0 would (through the run store)."""
    run_stage(store, plan.stage, plan.key, plan.config, lambda artifact, resume: metrics,
              upstream=plan.upstream)  # fmt: skip


def _snapshot(root: Path) -> dict[str, float]:
    return {str(p.relative_to(root)): p.stat().st_mtime_ns for p in root.rglob("*")}


def _record(monkeypatch: pytest.MonkeyPatch, store: RunStore, finish_vae: bool) -> list[tuple]:
    """Replace the stage functions: record (stage, folder, resume, vae metrics seen); the vae
    call finishes the vae artifact as rank 0 would after fit (when ``finish_vae``)."""
    calls: list[tuple] = []

    def stage_fn(cfg: Any, plan: pipeline.StagePlan, done: dict) -> Any:
        def fn(artifact: Any, resume: bool) -> dict:
            vae = done["vae"].metrics if "vae" in done else None
            calls.append((plan.stage, artifact.path, resume, vae))
            if plan.stage == "vae" and finish_vae:
                _finish(store, plan, {"checkpoint": "best.ckpt"})
            return {}

        return fn

    monkeypatch.setattr(pipeline, "_stage_fn", stage_fn)
    return calls


def test_the_follower_trains_what_rank0_trains_and_writes_nothing(
    tmp_path: Path, follower: None, monkeypatch: pytest.MonkeyPatch,
    caplog: pytest.LogCaptureFixture,
) -> None:  # fmt: skip
    caplog.set_level(logging.INFO, logger="meva.pipeline")
    cfg = _cfg(tmp_path)
    store = RunStore(tmp_path / "runs")
    vae, video, eval_ = pipeline.plan_stages(cfg)
    # Rank 0 is training the vae stage: its folder has config.yaml, the others are missing.
    store.artifact("vae", vae.key).path.mkdir(parents=True)
    store.artifact("vae", vae.key).write_config(vae.config, vae.upstream)
    calls = _record(monkeypatch, store, finish_vae=True)
    before = _snapshot(tmp_path)
    assert pipeline.run(cfg) is None
    vae_dir = store.artifact("vae", vae.key).path
    video_dir = store.artifact("video", video.key).path
    assert calls == [("vae", vae_dir, True, None),
                     ("video", video_dir, False, {"checkpoint": "best.ckpt"})]  # fmt: skip
    # Only "rank 0" (the finishing vae call) wrote: nothing in video/ or eval/, no lock taken
    # by the follower for the video key.
    after = {k for k in _snapshot(tmp_path) if k not in before}
    assert after and all(k.startswith(f"runs/vae/{vae.key}") for k in after), sorted(after)
    assert not (tmp_path / "runs" / "video").exists() and not (tmp_path / "runs" / "eval").exists()
    messages = [r.getMessage() for r in caplog.records]
    assert f"eval {eval_.key}: rank 0 runs it alone (no training); this rank is done" in messages


def test_the_follower_mirrors_reuse_force_and_a_broken_artifact(
    tmp_path: Path, follower: None, monkeypatch: pytest.MonkeyPatch,
    caplog: pytest.LogCaptureFixture,
) -> None:  # fmt: skip
    caplog.set_level(logging.INFO, logger="meva.pipeline")
    cfg = _cfg(tmp_path)
    store = RunStore(tmp_path / "runs")
    vae, video, eval_ = pipeline.plan_stages(cfg)
    _finish(store, vae, {"checkpoint": "last.ckpt"})
    _finish(store, video, {"checkpoint": "model.pt"})
    calls = _record(monkeypatch, store, finish_vae=False)
    # video done: rank 0 only evaluates, so the follower trains nothing and writes nothing.
    before = _snapshot(tmp_path)
    assert pipeline.run(cfg) is None
    assert calls == [] and _snapshot(tmp_path) == before
    assert f"video {video.key}: done, rank 0 reuses it" in caplog.messages
    assert f"eval {eval_.key}: rank 0 runs it alone (no training); this rank is done" in (
        caplog.messages
    )
    # force=true: rank 0 recomputes every stage from scratch, so the follower trains the vae
    # (resume=False) and then waits for rank 0's new vae artifact, which never comes here.
    (store.artifact("vae", vae.key).path / MANIFEST_NAME).unlink()
    with pytest.raises(TimeoutError, match="for rank 0 to write the vae artifact"):
        pipeline.follow_rank0(_cfg(tmp_path, "force=true"), "LOCAL_RANK=1", wait_s=0.1)
    assert [(c[0], c[2]) for c in calls] == [("vae", False)]
    # A broken vae artifact (DONE, a listed file gone) that the run needs: rank 0 will refuse
    # it, so the follower stops at once (an error here would make Lightning kill rank 0).
    _finish(store, vae, {"checkpoint": "last.ckpt"})  # resumes the partial folder, done again
    (store.artifact("vae", vae.key).path / "metrics.json").unlink()
    shutil.rmtree(store.artifact("video", video.key).path)
    calls.clear()
    assert pipeline.run(cfg) is None
    assert calls == []
    assert f"vae {vae.key}: broken, rank 0 refuses it; this rank stops" in caplog.messages


def test_the_video_batches_are_dealt_out_over_the_ranks() -> None:
    from meva.training.video_stage import _RankBatches
    from meva.video.dataset import MixedBatchSampler

    sampler = MixedBatchSampler(num_2d=5, num_3d=7, batch_size=4, ratio_2d=0.5, num_batches=6,
                                seed=0)  # fmt: skip
    everything = list(sampler)
    shares = [list(_RankBatches(sampler, rank, 2)) for rank in (0, 1)]
    assert [len(_RankBatches(sampler, rank, 2)) for rank in (0, 1)] == [3, 3]
    assert shares[0] == everything[0::2] and shares[1] == everything[1::2]
    assert shares[0] != shares[1]
    with pytest.raises(ValueError, match="6 do not split evenly over 4 ranks"):
        _RankBatches(sampler, 0, 4)


# ----------------------------------------------------------------------------------------------
# End to end: python src/run.py trainer=ddp with two CPU processes


def _store_files(runs: Path) -> dict[str, list[str]]:
    """stage → files of its one artifact (relative, sorted); asserts one artifact per stage."""
    out = {}
    for stage in sorted(p.name for p in runs.iterdir() if p.is_dir()):
        keys = sorted(p for p in (runs / stage).iterdir() if p.is_dir())
        assert len(keys) == 1, f"{stage}: expected one artifact, found {[k.name for k in keys]}"
        out[stage] = sorted(f.relative_to(keys[0]).as_posix() for f in keys[0].rglob("*")
                            if f.is_file())  # fmt: skip
    return out


@pytest.mark.slow
def test_plain_ddp_with_two_cpu_processes_runs_the_meva_chain(tmp_path: Path) -> None:
    """trainer=ddp: Lightning re-launches run.py for rank 1, which trains vae and video with
    rank 0 in rank 0's folders and creates nothing in the store; one DONE artifact per stage."""
    env = {k: v for k, v in os.environ.items() if k not in RANK_VARIABLES}
    env["OMP_NUM_THREADS"] = "1"
    command = [sys.executable, str(ROOT / "src" / "run.py"), "experiment=ci", "trainer=ddp",
               "trainer.devices=2", "trainer.accelerator=cpu", "+trainer.enable_progress_bar=false",
               "+trainer.enable_model_summary=false", f"paths.root_dir={tmp_path}"]  # fmt: skip
    started = time.monotonic()
    proc = subprocess.run(command, cwd=ROOT, env=env, capture_output=True, text=True, timeout=900)
    wall = time.monotonic() - started
    output = proc.stdout + proc.stderr
    assert proc.returncode == 0, output[-6000:]
    assert "MEMBER: 2/2" in output, output[-3000:]
    logging.getLogger(__name__).info("plain ddp, 2 CPU processes, vae → video → eval: %.1f s", wall)

    (follower_log,) = (tmp_path / "outputs").rglob("train_ddp_process_1.log")
    text = follower_log.read_text()
    store = RunStore(tmp_path / "runs")
    keys = {a.stage: a.key for a in store.artifacts()}
    assert "DDP follower (LOCAL_RANK=1)" in text
    assert f"vae {keys['vae']}: training with rank 0 in" in text
    assert f"video {keys['video']}: training with rank 0 in" in text
    assert f"eval {keys['eval']}: rank 0 runs it alone" in text
    assert "Video training done on rank 1" in text

    assert all(a.status is Status.DONE for a in store.artifacts()), store.artifacts()
    files = _store_files(tmp_path / "runs")
    assert set(files) == {"vae", "video", "eval"}
    for stage, names in files.items():
        manifest = json.loads((tmp_path / "runs" / stage / keys[stage] / MANIFEST_NAME).read_text())
        # Every file is rank 0's (in its manifest): no stray file, folder or temp file.
        assert sorted(manifest["files"]) == [n for n in names if n != MANIFEST_NAME], stage
    common = {"config.yaml", "metrics.json", "provenance.json", "DONE"}
    assert common | {"best.ckpt", "last.ckpt", "metrics.md", "logs/metrics.csv"} <= set(
        files["vae"]
    )
    assert common | {"model.pt", "checkpoints/best.ckpt", "checkpoints/last.ckpt"} <= set(
        files["video"]
    )
    assert common | {"metrics.md", "per_sequence.json"} <= set(files["eval"])
    assert sorted(p.name for p in (tmp_path / "runs").iterdir()) == ["eval", "vae", "video"]
    for stage in files:  # beside each key folder only its lock
        assert sorted(p.name for p in (tmp_path / "runs" / stage).iterdir()) == sorted(
            [keys[stage], f"{keys[stage]}.lock"]
        )
