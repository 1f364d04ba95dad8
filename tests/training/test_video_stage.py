"""The video and eval stages end to end on a tiny simulated benchmark: checkpoints, model
selection on the validation split only, exact resume, evaluation with post-filters, VIBE with its
discriminator, and the clear errors (no VAE artifact, windows, feature sizes)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
import torch
from hydra import compose, initialize_config_dir
from omegaconf import OmegaConf

from meva.training import video_stage
from meva.training.vae_module import VAELitModule

pytestmark = [
    pytest.mark.filterwarnings("ignore:Checkpoint directory .* exists and is not empty"),
    pytest.mark.filterwarnings("ignore:Experiment logs directory .* exists and is not empty"),
    pytest.mark.filterwarnings("ignore:The given NumPy array is not writable"),
    pytest.mark.filterwarnings("ignore:.*does not have many workers"),
]
CONF = Path(__file__).resolve().parents[2] / "conf"
SPLITS = {"train": ("wild3d", "studio3d", "wild2d"), "val": ("wild", "studio"),
          "test": ("wild", "studio")}  # fmt: skip
TINY = [
    "trainer=ci", "motion.subjects_per_split.train=3", "motion.subjects_per_split.val=1",
    "motion.subjects_per_split.test=1", "motion.clips_per_subject=1", "motion.seconds=3",
    "video.feature_dim=16", "video.backbone.hidden_dim=32",
    *(f"video.splits.{split}.{name}.{key}={value}" for split, names in SPLITS.items()
      for name in names for key, value in (("sequences", 2), ("frames", 40))),
    "vae.model.window=12", "vae.model.latent_dim=4", "vae.model.encoder_hidden=8",
    "vae.model.decoder_hidden=8", "vae.model.mlp_hidden=[8]", "vae.model.init_mlp_hidden=[8]",
    "model.encoder.hidden_size=8", "model.regressor.hidden_dim=16",
    "model.training.batch_size=4", "model.training.iters_per_epoch=3", "model.training.epochs=2",
    "model.training.lr=1e-3", "model.training.eval_chunk_size=4",
]  # fmt: skip


@pytest.fixture(scope="module")
def root(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """One project root per module, so the tiny benchmark is filmed once."""
    return tmp_path_factory.mktemp("video_stage")


def _cfg(root: Path, *overrides: str):
    with initialize_config_dir(str(CONF), version_base="1.3"):
        return compose("config", overrides=[*TINY, f"paths.root_dir={root}", *overrides])


@pytest.fixture(scope="module")
def vae_checkpoint(root: Path) -> Path:
    """A VAE checkpoint in the vae stage's format (weights untrained: the mechanics matter)."""
    cfg = _cfg(root)
    torch.manual_seed(0)
    module = VAELitModule(model=OmegaConf.to_container(cfg.vae.model))
    path = root / "vae" / "best.ckpt"
    path.parent.mkdir(parents=True, exist_ok=True)
    torch.save({"state_dict": module.state_dict(), "hyper_parameters": dict(module.hparams)}, path)
    return path


@pytest.fixture(scope="module")
def trained(root: Path, vae_checkpoint: Path) -> tuple[Path, dict, list[str]]:
    """A tiny MEVA run; also records which splits the stage read (the test split must not be)."""
    out = root / "runs" / "meva"
    seen: list[str] = []
    real = video_stage.video_split

    def guarded(cfg, split):
        seen.append(split)
        return real(cfg, split)

    with pytest.MonkeyPatch.context() as patch:
        patch.setattr(video_stage, "video_split", guarded)
        metrics = video_stage.run_video_stage(_cfg(root), out, resume=False,
                                              vae_checkpoint=vae_checkpoint)  # fmt: skip
    return out, metrics, seen


def test_video_stage_trains_selects_on_validation_and_exports(vae_checkpoint, trained) -> None:
    out, metrics, seen = trained
    assert seen == ["train", "val"]  # model selection never sees the test split
    for name in ("checkpoints/best.ckpt", "checkpoints/last.ckpt", "model.pt", "metrics.json",
                 "logs/metrics.csv"):  # fmt: skip
        assert (out / name).is_file(), name
    assert any((out / "tb").iterdir())
    assert metrics["global_step"] == 2 * 3 and metrics["model"] == "meva"
    assert json.loads((out / "metrics.json").read_text())["val"] == metrics["val"]
    best = torch.load(out / "checkpoints" / "best.ckpt", map_location="cpu", weights_only=True)
    last = torch.load(out / "checkpoints" / "last.ckpt", map_location="cpu", weights_only=True)
    assert last["global_step"] == 6  # the latest state, whether or not it was the best
    states = [c for k, c in best["callbacks"].items() if k.startswith("ModelCheckpoint")]
    scores = [c["best_model_score"] for c in states if c.get("best_model_score") is not None]
    assert scores[0].item() == pytest.approx(metrics["val"]["pa_mpjpe"])
    assert metrics["selected"].startswith("checkpoints/best.ckpt")
    log = (out / "logs" / "metrics.csv").read_text()
    assert "val/pa_mpjpe" in log and "train/kp2d" in log and "train/loss" in log
    # The frozen VAE is exported unchanged: no gradient ever reached it.
    model_state = torch.load(out / "model.pt", map_location="cpu", weights_only=True)["state_dict"]
    vae_state = torch.load(vae_checkpoint, map_location="cpu", weights_only=True)["state_dict"]
    for key, value in vae_state.items():
        assert torch.equal(model_state[key], value), key


def test_eval_stage_scores_every_test_set_with_the_protocol(root, trained) -> None:
    out, _, _ = trained
    plain = video_stage.run_eval_stage(_cfg(root), root / "eval" / "plain", out / "model.pt")
    assert set(plain["test"]) == {"wild", "studio"}
    # Sweeps optimise the validation number of the evaluated model, never a test number.
    assert plain["optimized_metric"] == trained[1]["val"]["pa_mpjpe"]
    for metrics in plain["test"].values():
        for key in ("mpjpe", "pa_mpjpe", "accel_error", "pve", "mpjpe_occluded"):
            assert key in metrics and metrics[key] == metrics[key], key  # present, not NaN
    assert "post-filter=none" in plain["protocol"] and "W=12 O=10 seam=cut" in plain["protocol"]
    filtered = video_stage.run_eval_stage(_cfg(root, "+ablation=slerp_filter"),
                                          root / "eval" / "slerp", out / "model.pt")  # fmt: skip
    assert "post-filter=average" in filtered["protocol"]
    # The average filter smooths the rotations, so the predicted joints accelerate less.
    for name in ("wild", "studio"):
        assert filtered["test"][name]["accel"] < plain["test"][name]["accel"]
    table = (root / "eval" / "plain" / "metrics.md").read_text()
    assert "| wild |" in table and "PA-MPJPE" in table


@pytest.mark.slow
def test_resume_continues_exactly(root, vae_checkpoint) -> None:
    whole = root / "runs" / "whole"
    video_stage.run_video_stage(_cfg(root), whole, False, vae_checkpoint)
    parts = root / "runs" / "parts"
    video_stage.run_video_stage(_cfg(root, "model.training.epochs=1"), parts, False,
                                vae_checkpoint)  # fmt: skip
    resumed = video_stage.run_video_stage(_cfg(root), parts, True, vae_checkpoint)
    assert resumed["global_step"] == 6

    def weights(path: Path) -> dict[str, torch.Tensor]:
        return torch.load(path, map_location="cpu", weights_only=True)["state_dict"]

    a, b = weights(whole / "checkpoints/last.ckpt"), weights(parts / "checkpoints/last.ckpt")
    assert a.keys() == b.keys()
    for key in a:
        torch.testing.assert_close(a[key], b[key], rtol=0, atol=0, msg=key)


def test_vibe_trains_without_vae_and_with_its_discriminator(root) -> None:
    cfg = _cfg(root, "+ablation=vibe", "model.seqlen=8",
               "model.discriminator.enabled=true", "model.discriminator.hidden_size=8",
               "model.discriminator.attention_size=8", "model.training.epochs=1")  # fmt: skip
    out = root / "runs" / "vibe"
    metrics = video_stage.run_video_stage(cfg, out, resume=False, vae_checkpoint=None)
    # Manual optimisation: Lightning counts both optimisers' steps.
    assert metrics["model"] == "vibe" and metrics["global_step"] == 2 * 3
    log = (out / "logs" / "metrics.csv").read_text()
    assert "train/disc_real" in log and "train/adv_gen" in log
    body = video_stage.build_body_model(**OmegaConf.to_container(cfg.body))
    model, meta = video_stage.load_video_model(out / "model.pt", body)
    assert model.discriminator is not None and meta["vae"] is None


def test_missing_vae_artifact_says_what_to_run(root, monkeypatch) -> None:
    monkeypatch.setattr(video_stage, "video_split", lambda *a: pytest.fail("read data first"))
    with pytest.raises(FileNotFoundError, match=r"run `python src/run.py stage=vae`"):
        video_stage.run_video_stage(_cfg(root), root / "runs" / "x", False, None)
    with pytest.raises(FileNotFoundError, match=r"does not exist.*stage=vae"):
        video_stage.run_video_stage(_cfg(root), root / "runs" / "x", False, root / "nope.ckpt")


def test_vae_of_another_architecture_or_window_is_refused(root, vae_checkpoint, monkeypatch):
    monkeypatch.setattr(video_stage, "video_split", lambda *a: pytest.fail("read data first"))
    with pytest.raises(ValueError, match="latent_dim"):
        video_stage.run_video_stage(_cfg(root, "vae.model.latent_dim=6"), root / "runs" / "y",
                                    False, vae_checkpoint)  # fmt: skip
    with pytest.raises(ValueError, match=r"window 12.*vae\.model\.window=10"):
        video_stage.run_video_stage(_cfg(root, "vae.model.window=10"), root / "runs" / "y",
                                    False, vae_checkpoint)  # fmt: skip


def test_eval_rejects_windows_and_features_the_model_cannot_run(root, trained) -> None:
    out, _, _ = trained
    with pytest.raises(ValueError, match=r"eval\.window=20 is longer than the model's VAE window"):
        video_stage.run_eval_stage(_cfg(root, "eval.window=20"), root / "eval" / "w",
                                   out / "model.pt")  # fmt: skip
    with pytest.raises(ValueError, match="trained on 16-d features"):
        video_stage.run_eval_stage(_cfg(root, "video.feature_dim=8"), root / "eval" / "d",
                                   out / "model.pt")  # fmt: skip
    with pytest.raises(FileNotFoundError, match="stage=video"):
        video_stage.run_eval_stage(_cfg(root), root / "eval" / "m", root / "missing.pt")


def test_unknown_model_keys_fail_before_any_work(root, monkeypatch) -> None:
    monkeypatch.setattr(video_stage, "video_split", lambda *a: pytest.fail("read data first"))
    with pytest.raises(ValueError, match=r"model\.training: unknown key\(s\) \['lrr'\]"):
        video_stage.run_video_stage(_cfg(root, "+model.training.lrr=1"), root / "z", False, None)
    with pytest.raises(ValueError, match=r"model: unknown key\(s\) \['use_stee'\]"):
        video_stage.run_video_stage(_cfg(root, "+model.use_stee=false"), root / "z", False, None)
    with pytest.raises(TypeError, match="hidden_sise"):
        cfg = _cfg(root, "+ablation=no_pretrained_vae", "+model.encoder.hidden_sise=3")
        video_stage.run_video_stage(cfg, root / "z", False, None)


def test_no_pretrained_vae_needs_no_artifact_and_normalises_from_the_data(root) -> None:
    cfg = _cfg(root, "+ablation=no_pretrained_vae", "model.training.epochs=1")
    assert cfg.vae.model.normalize  # the quickstart VAE works on standardised poses
    out = root / "runs" / "scratch"
    metrics = video_stage.run_video_stage(cfg, out, resume=False, vae_checkpoint=None)
    assert metrics["global_step"] == 3
    state = torch.load(out / "model.pt", map_location="cpu", weights_only=True)["state_dict"]
    std = state["vae.pose_std"]
    # Statistics of the training split's SMPL labels, not the identity defaults.
    assert not torch.allclose(std, torch.ones_like(std)) and bool((std > 0).all())
