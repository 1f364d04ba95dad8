"""Every ``conf/ablation/*.yaml`` composes with Hydra, builds its video model at tiny sizes
(``experiment=ci``), and changes exactly what it names (MEVA_REFERENCE §8)."""

from __future__ import annotations

from dataclasses import astuple
from pathlib import Path
from typing import Any

import pytest
import torch
from hydra import compose, initialize_config_dir
from omegaconf import OmegaConf

from meva.geometry.body import BodyModel
from meva.models.meva import MEVA
from meva.models.vae import MotionVAE
from meva.models.vibe import VIBE
from meva.training.vae_module import parse_curriculum
from meva.training.video_model import build_video_model, check_model_config

CONF = Path(__file__).resolve().parents[1] / "conf"
ABLATIONS = sorted(p.stem for p in (CONF / "ablation").glob("*.yaml"))
FEATURES = 16

# What each ablation may change (dotted leaf keys of the resolved config; `tags` aside), and,
# for a model-group swap, the group's name.
VAE_AUGMENT = {"augment.*"}
EXPECTED: dict[str, set[str]] = {
    "no_ste": {"model.use_ste"},
    "vme_only": {"model.use_mrr"},
    "no_pretrained_vae": {"model.pretrained_vae"},
    "window_16": {"model.seqlen", "vae.model.window", "eval.window"},
    "window_30": {"model.seqlen", "vae.model.window", "eval.window"},
    "window_90": {"model.seqlen", "vae.model.window", "eval.window"},
    "vibe": {"model.*", "eval.window"},
    "vibe_90": {"model.*", "eval.window"},
    "no_aug": VAE_AUGMENT,
    "rr_only": VAE_AUGMENT,
    "fr_lr": VAE_AUGMENT,
    "slerp_filter": {"eval.post_filter"},
    "latent_match": {"model.loss.w_latent"},
    "vme_motion": {"model.loss.w_vme_motion"},
    "vae_encoder_code": {"model.motion_code", "model.loss.w_coarse"},
    "vae_encoder_tuned": {"model.motion_code", "model.loss.w_coarse"},
    "code_projection": {
        "model.motion_code",
        "model.loss.w_coarse",
        "model.code_projection.steps",
        "model.code_projection.lr",
        "model.code_projection.train_steps",
    },
    "latent_init": {"model.latent_init"},
}
# What an ablation changes only under some size presets (allowed, not required, at ci sizes).
MAY_CHANGE: dict[str, set[str]] = {"window_90": {"vae.train.window_curriculum"}}


def _compose(*overrides: str, experiment: str = "ci"):
    with initialize_config_dir(str(CONF), version_base="1.3"):
        overrides = [f"experiment={experiment}", "paths.root_dir=/nonexistent", *overrides]
        return compose("config", overrides=overrides)


def _leaves(node: Any, prefix: str = "") -> dict[str, Any]:
    if isinstance(node, dict):
        out: dict[str, Any] = {}
        for key, value in node.items():
            out.update(_leaves(value, f"{prefix}{key}."))
        return out
    return {prefix[:-1]: node}


def _resolved(cfg) -> dict[str, Any]:
    groups = ("model", "vae", "video", "eval", "augment", "motion", "body")
    keep = {k: cfg[k] for k in (*groups, "long_window_vae")}  # the last: read by window_90
    resolved = OmegaConf.to_container(OmegaConf.create(keep), resolve=True)
    return _leaves({k: resolved[k] for k in groups})


def _covered(key: str, allowed: set[str]) -> bool:
    return any(key == a or (a.endswith(".*") and key.startswith(a[:-1])) for a in allowed)


@pytest.fixture(scope="module")
def base() -> dict[str, Any]:
    return _resolved(_compose())


@pytest.fixture(scope="module")
def body() -> BodyModel:
    return BodyModel.builtin()


def _model(cfg, body: BodyModel) -> MEVA | VIBE:
    model_cfg = OmegaConf.to_container(cfg.model, resolve=True)
    vae = (
        MotionVAE(**OmegaConf.to_container(cfg.vae.model)) if model_cfg["name"] == "meva" else None
    )
    torch.manual_seed(0)
    return build_video_model(model_cfg, FEATURES, body, vae)


def test_every_ablation_has_expectations() -> None:
    assert set(ABLATIONS) == set(EXPECTED), "add the new ablation's expected changes to EXPECTED"


@pytest.mark.parametrize("name", ABLATIONS)
def test_ablation_composes_builds_and_changes_only_what_it_names(name, base, body) -> None:
    cfg = _compose(f"+ablation={name}")
    assert name in cfg.tags
    changed = {k for k, v in _resolved(cfg).items() if base.get(k, object()) != v}
    changed |= set(base) - set(_resolved(cfg))  # keys the ablation removed
    allowed = EXPECTED[name] | MAY_CHANGE.get(name, set())
    unexpected = {k for k in changed if not _covered(k, allowed)}
    assert not unexpected, f"+ablation={name} also changes {sorted(unexpected)}"
    named = {k for k in EXPECTED[name] if not k.endswith(".*")}
    assert named <= changed, f"+ablation={name} does not change {sorted(named - changed)}"
    model = _model(cfg, body).train()
    out = model(torch.randn(2, min(cfg.model.seqlen, 12), FEATURES))
    assert out["joints3d"].shape[:2] == (2, min(cfg.model.seqlen, 12))


def test_no_ste_feeds_raw_features_to_e_motion(body) -> None:
    model = _model(_compose("+ablation=no_ste"), body).eval()
    assert model.ste is None
    seen = {}
    model.motion_encoder.register_forward_hook(lambda m, args, out: seen.update(x=args[0]))
    x = torch.randn(2, 8, FEATURES)
    model(x)
    assert torch.equal(seen["x"], x)
    assert _model(_compose(), body).ste is not None


def test_vme_only_returns_the_vme_pose_unchanged(body) -> None:
    out = _model(_compose("+ablation=vme_only"), body).eval()(torch.randn(2, 8, FEATURES))
    assert torch.equal(out["pose_6d"], out["vme_pose_6d"])
    default = _model(_compose(), body).eval()(torch.randn(2, 8, FEATURES))
    assert not torch.equal(default["pose_6d"], default["vme_pose_6d"])


@pytest.mark.parametrize(
    ("ablation", "decoder_learns"), [(None, False), ("no_pretrained_vae", True)]
)
def test_vae_decoder_gets_gradient_only_without_pretraining(ablation, decoder_learns, body) -> None:
    overrides = [f"+ablation={ablation}"] if ablation else []
    model = _model(_compose(*overrides), body).train()
    model(torch.randn(2, 8, FEATURES))["joints3d"].square().sum().backward()
    decoder = [p for m in (model.vae.decoder_cell, model.vae.decoder_mlp, model.vae.decoder_out)
               for p in m.parameters()]  # fmt: skip
    got = [p.grad is not None and bool(p.grad.abs().sum() > 0) for p in decoder]
    assert all(got) if decoder_learns else not any(got)
    assert all(p.grad is not None for p in model.regressor.parameters())


@pytest.mark.parametrize(("ablation", "seqlen"), [("vibe", 16), ("vibe_90", 90)])
def test_vibe_has_no_vae(ablation, seqlen, body) -> None:
    cfg = _compose(f"+ablation={ablation}")
    model = _model(cfg, body)
    assert isinstance(model, VIBE) and model.seqlen == seqlen == cfg.eval.window
    assert not any(isinstance(m, MotionVAE) for m in model.modules())
    assert not model.encoder.gru.bidirectional


@pytest.mark.parametrize("window", [16, 30, 90])
def test_the_window_ablations_set_model_vae_and_eval_windows_together(window: int) -> None:
    cfg = _compose(f"+ablation=window_{window}")
    assert cfg.model.seqlen == cfg.vae.model.window == cfg.eval.window == window


@pytest.mark.parametrize(
    ("experiment", "expected"),
    [("quickstart", [(0, 30, 1.0), (1000, 90, 0.33)]), ("paper", []), ("ci", [])],
)
def test_window_90_trains_its_vae_by_the_presets_long_window_curriculum(
    experiment: str, expected: list
) -> None:
    """At quickstart sizes W = 90 from scratch diverges, so window_90 takes the preset's
    curriculum; the paper trains at W = 90 from the first step, and no default VAE has one."""

    def curriculum(*overrides: str) -> list:
        cfg = _compose(*overrides, experiment=experiment)
        stages = OmegaConf.to_container(cfg.vae.train.window_curriculum, resolve=True)
        return [astuple(s) for s in parse_curriculum(stages, cfg.vae.model.window)]

    assert curriculum("+ablation=window_90") == expected
    assert curriculum() == []


@pytest.mark.parametrize(("other", "match"), [
    ("no_pretrained_vae", "needs model.pretrained_vae=true"),
    ("latent_init", "no model.latent_init"),
])  # fmt: skip
def test_vae_encoder_code_refuses_what_it_cannot_combine_with(other: str, match: str) -> None:
    cfg = _compose(f"+ablation=[vae_encoder_code,{other}]")
    with pytest.raises(ValueError, match=match):
        check_model_config(OmegaConf.to_container(cfg.model, resolve=True))
    model_cfg = OmegaConf.to_container(_compose("+ablation=vae_encoder_code").model, resolve=True)
    check_model_config(model_cfg)  # alone it is fine
    with pytest.raises(ValueError, match="motion_code: expected one of"):
        check_model_config({**model_cfg, "motion_code": "gru"})
