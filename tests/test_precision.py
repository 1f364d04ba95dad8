"""The precision switch (meva.precision): how ``auto`` resolves, where the resolved value goes
(stage keys, Lightning, the protocol card, provenance), and what bf16-mixed computes: the fused
GRU recurrences and the decoder run their products in bf16 and stay close to fp32, while the
body model and the outputs stay fp32. The suite's conftest makes ``auto`` resolve to fp32 (a CPU
without bf16); tests here that need the other answer patch it back."""

from __future__ import annotations

import json
import logging
from pathlib import Path

import pytest
import torch
import yaml

import meva.precision
from ci_config import ci_cfg
from meva import pipeline
from meva.geometry.body import BodyModel
from meva.models.projection import parameter_outputs
from meva.models.temporal import TemporalEncoder
from meva.models.vae import MotionVAE
from meva.precision import (
    inference_precision,
    lightning_precision,
    resolve_precision,
    run_precision,
    trainer_precision,
)

pytestmark = [
    pytest.mark.filterwarnings("ignore:Checkpoint directory .* exists and is not empty"),
    pytest.mark.filterwarnings("ignore:The given NumPy array is not writable"),
    pytest.mark.filterwarnings("ignore:.*does not have many workers"),
]


def bf16_autocast() -> torch.autocast:
    return torch.autocast("cpu", dtype=torch.bfloat16)


@pytest.fixture
def native_bf16(monkeypatch: pytest.MonkeyPatch) -> None:
    """A machine with native bf16 (AVX512-BF16 / AMX)."""
    monkeypatch.setattr(meva.precision, "hardware_bf16", lambda device_type="cpu": True)


def test_auto_follows_the_hardware(monkeypatch, caplog) -> None:
    assert resolve_precision("auto") == "fp32"  # conftest: no native bf16
    assert resolve_precision("fp32") == "fp32"
    with caplog.at_level(logging.WARNING, logger="meva.precision"):
        assert resolve_precision("bf16-mixed") == "bf16-mixed"  # kept, but said to be slow
    assert "emulates it, slower than precision=fp32" in caplog.text
    monkeypatch.setattr(meva.precision, "hardware_bf16", lambda device_type="cpu": True)
    assert resolve_precision("auto") == "bf16-mixed"
    assert lightning_precision("fp32") == "32-true"
    assert lightning_precision("bf16-mixed") == "bf16-mixed"


def test_bad_precisions_are_refused(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match=r"precision: expected one of \['auto', 'fp32'"):
        resolve_precision("fp16")
    with pytest.raises(ValueError, match="expected a resolved precision"):
        lightning_precision("auto")
    cfg = ci_cfg(tmp_path, "vae", "+trainer.precision=bf16-mixed")
    with pytest.raises(ValueError, match=r"trainer.precision=bf16-mixed: the precision is the"):
        trainer_precision(cfg)


def test_the_resolved_precision_is_in_every_stage_key(tmp_path: Path, native_bf16) -> None:
    def keys(*overrides: str) -> dict[str, str]:
        plans = pipeline.plan_stages(ci_cfg(tmp_path, "all", *overrides))
        assert {p.config["precision"] for p in plans} <= {"fp32", "bf16-mixed"}
        return {p.stage: p.key for p in plans}

    auto, fp32, bf16 = keys(), keys("precision=fp32"), keys("precision=bf16-mixed")
    assert auto == bf16  # auto is hashed as what it resolved to, never as "auto"
    assert all(fp32[stage] != bf16[stage] for stage in ("vae", "video", "eval"))
    assert run_precision(ci_cfg(tmp_path, "all")) == "bf16-mixed"


def test_fused_recurrences_run_in_bf16_close_to_fp32() -> None:
    """Under autocast the VAE (fused encoder scan and decoder loop) and the temporal encoder's
    fused scan differ from fp32 by bf16 rounding only: outputs and every gradient within a few
    per cent, and not bit-equal (the products really ran in bf16)."""
    torch.manual_seed(0)
    vae = MotionVAE(window=12, latent_dim=16, encoder_hidden=32, decoder_hidden=32,
                    mlp_hidden=[32], init_mlp_hidden=[32], delta_decoding=True).eval()  # fmt: skip
    enc = TemporalEncoder(24, 24, hidden_size=32, num_layers=2, bidirectional=True)
    x, f = torch.randn(8, 12, 144), torch.randn(4, 10, 24)

    def run(autocast: bool) -> tuple[torch.Tensor, torch.Tensor, list[torch.Tensor]]:
        vae.zero_grad(), enc.zero_grad()
        with torch.autocast("cpu", dtype=torch.bfloat16, enabled=autocast):
            recon, y = vae(x).recon, enc(f)
        assert recon.dtype == torch.float32  # the recurrences' states and outputs stay fp32
        (recon.float().square().sum() + y.float().square().sum()).backward()
        params = [*vae.parameters(), *enc.parameters()]
        return recon.float(), y.float(), [p.grad.clone() for p in params if p.grad is not None]

    r32, y32, g32 = run(False)
    r16, y16, g16 = run(True)
    for a, b in [(r32, r16), (y32, y16), *zip(g32, g16, strict=True)]:
        rel = ((a - b).norm() / a.norm()).item()
        assert 1e-6 < rel < 0.05, rel


def test_body_and_outputs_stay_fp32_under_autocast() -> None:
    body = BodyModel.builtin()
    g = torch.Generator().manual_seed(0)
    pose = 0.3 * torch.randn(2, 5, 144, generator=g)
    shape, cam = torch.randn(2, 5, 10, generator=g), torch.rand(2, 5, 3, generator=g) + 0.5
    exact = parameter_outputs(body, pose, shape, cam)
    with bf16_autocast():
        mixed = parameter_outputs(body, pose.bfloat16(), shape, cam)  # a bf16 head's output
    assert mixed["joints3d"].dtype == torch.float32
    pose16 = pose.bfloat16().float()  # the only rounding: the input's own
    torch.testing.assert_close(mixed["joints3d"], parameter_outputs(body, pose16, shape,
                                                                    cam)["joints3d"])  # fmt: skip
    assert (mixed["joints3d"] - exact["joints3d"]).abs().max() < 0.02  # metres


def test_inference_precision_leaves_an_enclosing_autocast_alone() -> None:
    with bf16_autocast(), inference_precision("fp32"):
        assert torch.is_autocast_enabled("cpu")
    with inference_precision("bf16-mixed"):
        assert torch.get_autocast_dtype("cpu") == torch.bfloat16 and torch.is_autocast_enabled(
            "cpu"
        )
    assert not torch.is_autocast_enabled("cpu")


def test_a_cpu_without_bf16_runs_every_stage_in_fp32(tmp_path: Path) -> None:
    """The forced fp32 path (conftest: no native bf16): precision=auto trains and evaluates in
    fp32, and every stage says so in its config and provenance; the VAE's protocol and the
    eval stage's card name it."""
    pipeline.run(ci_cfg(tmp_path, "all"))
    for stage in ("vae", "video", "eval"):
        (artifact,) = [p.parent for p in (tmp_path / "runs" / stage).glob("*/DONE")]
        config = yaml.safe_load((artifact / "config.yaml").read_text())["config"]
        assert config["precision"] == "fp32", stage
        provenance = json.loads((artifact / "provenance.json").read_text())
        assert provenance["precision"] == "fp32" and "cpu_bf16" in provenance["platform"]
        metrics = json.loads((artifact / "metrics.json").read_text())
        if stage == "vae":
            assert metrics["protocol"]["precision"] == "fp32"
        if stage == "eval":
            assert metrics["protocol"].endswith(" | precision=fp32")
