"""The stage chain through the run store, end to end at CI sizes (experiment=ci, trainer=ci):
a sweep of MEVA ablations trains one VAE, an eval-only change re-runs only eval, stage=plan runs
nothing, and a half-deleted artifact is refused until force=true."""

from __future__ import annotations

import logging
import re
import shutil
from pathlib import Path

import pytest

from ci_config import ci_cfg
from meva import pipeline
from meva.store import BrokenArtifactError

pytestmark = [
    pytest.mark.filterwarnings("ignore:Checkpoint directory .* exists and is not empty"),
    pytest.mark.filterwarnings("ignore:Experiment logs directory .* exists and is not empty"),
    pytest.mark.filterwarnings("ignore:The given NumPy array is not writable"),
    pytest.mark.filterwarnings("ignore:.*does not have many workers"),
]


@pytest.fixture(scope="module")
def root(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """One project root for the module, so the tiny corpora are generated once."""
    return tmp_path_factory.mktemp("pipeline")


def _cfg(root: Path, *overrides: str):
    return ci_cfg(root, "all", *overrides)


def _artifacts(root: Path, stage: str) -> list[str]:
    folder = root / "runs" / stage
    return sorted(p.name for p in folder.iterdir() if p.is_dir()) if folder.is_dir() else []


def _outcomes(caplog: pytest.LogCaptureFixture) -> dict[str, str]:
    """stage → outcome, from the pipeline's '── <stage> <key>: <outcome> in <N> s wall' log lines
    of one run."""
    outcome = r"(reused|computed|resumed|recomputed)"
    line = re.compile(rf"── (vae|video|eval) \S+: {outcome} in \d+ s wall")
    matches = (line.fullmatch(r.getMessage()) for r in caplog.records if r.name == "meva.pipeline")
    return {m[1]: m[2] for m in matches if m}


def test_plan_runs_nothing_and_keys_follow_their_dependencies(root: Path) -> None:
    base = {p.stage: p.key for p in pipeline.plan_stages(_cfg(root, "stage=plan"))}
    assert list(base) == ["vae", "video", "eval"]
    assert pipeline.run(_cfg(root, "stage=plan")) is None
    assert not (root / "runs").exists() or not any((root / "runs").rglob("DONE"))
    no_ste = {p.stage: p.key for p in pipeline.plan_stages(_cfg(root, "+ablation=no_ste"))}
    assert no_ste["vae"] == base["vae"] and no_ste["video"] != base["video"]
    filtered = {
        p.stage: p.key for p in pipeline.plan_stages(_cfg(root, "eval.post_filter=average"))
    }
    assert filtered["video"] == base["video"] and filtered["eval"] != base["eval"]
    no_aug = {p.stage: p.key for p in pipeline.plan_stages(_cfg(root, "augment=none"))}
    assert no_aug["vae"] != base["vae"] and no_aug["video"] != base["video"]
    vibe = [p.stage for p in pipeline.plan_stages(_cfg(root, "+ablation=vibe"))]
    assert vibe == ["video", "eval"]
    assert [p.stage for p in pipeline.plan_stages(_cfg(root, "stage=vae"))] == ["vae"]
    with pytest.raises(ValueError, match="stage: expected one of"):
        pipeline.plan_stages(_cfg(root, "stage=train"))


def test_a_sweep_of_three_meva_ablations_trains_the_vae_once(
    root: Path, caplog: pytest.LogCaptureFixture
) -> None:
    caplog.set_level(logging.INFO, logger="meva.pipeline")
    seen = []
    for overrides in ([], ["+ablation=no_ste"], ["+ablation=vme_only"]):
        caplog.clear()
        value = pipeline.run(_cfg(root, *overrides))
        assert value is not None and value == value  # the eval stage's PA-MPJPE, not NaN
        seen.append(_outcomes(caplog))
    assert seen[0] == {"vae": "computed", "video": "computed", "eval": "computed"}
    headers = [r.getMessage() for r in caplog.records if r.getMessage().startswith("── ")]
    # The last run: each stage opens with what it does and closes with its outcome and wall time.
    vae_header = r"train the motion VAE <vae=vae_v2> on motion=synthetic, then score its"
    assert re.fullmatch(rf"── vae \S+: {vae_header} reconstruction of held-out motion", headers[0])
    video_header = r"train the video model <model=meva> on video=synthetic, selecting the"
    assert re.fullmatch(rf"── video \S+: {video_header} checkpoint on the validation split",
                        headers[2])  # fmt: skip
    assert headers[4].startswith("── eval ") and "test sets" in headers[4]
    assert seen[1]["vae"] == "reused" and seen[2]["vae"] == "reused"
    assert seen[1]["video"] == "computed" and seen[2]["video"] == "computed"
    assert len(_artifacts(root, "vae")) == 1
    assert len(_artifacts(root, "video")) == 3 and len(_artifacts(root, "eval")) == 3
    for stage in ("vae", "video", "eval"):
        for key in _artifacts(root, stage):
            folder = root / "runs" / stage / key
            for name in ("config.yaml", "metrics.json", "provenance.json", "DONE"):
                assert (folder / name).is_file(), f"{stage}/{key} lacks {name}"


def test_an_eval_only_change_reuses_the_trained_model(
    root: Path, caplog: pytest.LogCaptureFixture
) -> None:
    caplog.set_level(logging.INFO, logger="meva.pipeline")
    pipeline.run(_cfg(root))  # reused from the sweep above (or computed when run alone)
    caplog.clear()
    pipeline.run(_cfg(root, "eval.post_filter=average"))
    # The trained video model is reused and only eval runs; the VAE is not even needed.
    assert _outcomes(caplog) == {"video": "reused", "eval": "computed"}


def test_a_finished_evaluation_does_not_need_its_upstream_artifacts(
    root: Path, caplog: pytest.LogCaptureFixture
) -> None:
    cfg = _cfg(root, "seed=3")
    pipeline.run(cfg)
    vae, _, _ = pipeline.plan_stages(cfg)
    shutil.rmtree(root / "runs" / "vae" / vae.key)
    caplog.set_level(logging.INFO, logger="meva.pipeline")
    caplog.clear()
    pipeline.run(cfg)
    assert _outcomes(caplog) == {"eval": "reused"}
    assert not (root / "runs" / "vae" / vae.key).exists()


def test_a_half_deleted_artifact_is_refused_until_force(
    root: Path, caplog: pytest.LogCaptureFixture
) -> None:
    cfg = _cfg(root, "stage=vae")
    pipeline.run(cfg)
    (vae,) = [p for p in pipeline.plan_stages(cfg)]
    victim = root / "runs" / "vae" / vae.key / "metrics.json"
    victim.unlink()
    with pytest.raises(BrokenArtifactError, match=r"metrics\.json.*missing(.|\n)*force=true"):
        pipeline.run(cfg)
    caplog.set_level(logging.INFO, logger="meva.pipeline")
    caplog.clear()
    pipeline.run(_cfg(root, "stage=vae", "force=true"))
    assert _outcomes(caplog)["vae"] == "recomputed"
    assert victim.is_file()


@pytest.mark.slow
def test_two_process_cpu_ddp_trains_the_vae(
    tmp_path: Path, capfd: pytest.CaptureFixture[str]
) -> None:
    """trainer=ddp_spawn with two CPU processes: Lightning's DDP strategy, results in the store."""
    cfg = _cfg(tmp_path, "stage=vae", "trainer=ddp_spawn", "trainer.accelerator=cpu",
               "trainer.devices=2", "+trainer.enable_progress_bar=false")  # fmt: skip
    value = pipeline.run(cfg)
    (vae,) = pipeline.plan_stages(cfg)
    folder = tmp_path / "runs" / "vae" / vae.key
    assert value is not None and (folder / "DONE").is_file()
    assert (folder / "best.ckpt").is_file() or (folder / "last.ckpt").is_file()
    captured = capfd.readouterr()
    assert "MEMBER: 2/2" in captured.out + captured.err  # the second process joined
