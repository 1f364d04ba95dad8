"""VAELitModule pieces: the loss on a hand-computed case, the KLD formula, β warm-up, the lr
schedule and the window curriculum."""

from __future__ import annotations

import math

import pytest
import torch

from meva.models.vae import VAEOutput
from meva.training.vae_module import LossWeights, Schedule, VAELitModule, kl_divergence

TINY = dict(pose_dim=12, window=6, latent_dim=2, encoder_hidden=4, decoder_hidden=4,
            mlp_hidden=[5], init_mlp_hidden=[5])  # fmt: skip


def _module(**kwargs) -> VAELitModule:
    return VAELitModule(model=TINY, **kwargs)


def _hand_case() -> tuple[VAEOutput, torch.Tensor]:
    x = torch.zeros(2, 1, 12, dtype=torch.float64)
    recon = torch.stack([torch.ones(1, 12), 2 * torch.ones(1, 12)]).double()
    mu = torch.tensor([[1.0, 0.0], [0.0, 0.0]], dtype=torch.float64)
    logvar = torch.tensor([[0.0, math.log(2.0)], [0.0, 0.0]], dtype=torch.float64)
    return VAEOutput(recon=recon, mu=mu, logvar=logvar, z=mu), x


def test_loss_matches_hand_computation() -> None:
    out, x = _hand_case()
    terms = _module().loss_terms(out, x, step=0)
    # Squared errors: sample 1 twelve 1s, sample 2 twelve 4s -> (12 + 48) / 2 = 30.
    assert terms["mse"].item() == pytest.approx(30.0)
    # Root (first 6 dims): (6 + 24) / 2 = 15.
    assert terms["mse_root"].item() == pytest.approx(15.0)
    # KLD: -1/2 * [(1 + 0 - 1 - 1) + (1 + log 2 - 0 - 2)] / 2.
    kld = -0.5 * ((1 + 0 - 1 - 1) + (1 + math.log(2) - 0 - 2)) / 2
    assert terms["kld"].item() == pytest.approx(kld)
    assert terms["loss"].item() == pytest.approx(30.0 + 20.0 * 15.0 + 0.1 * kld)


def test_loss_weights_and_normalized_space_are_config_values() -> None:
    out, x = _hand_case()
    module = _module(loss=dict(recon_weight=2.0, root_weight=0.0, kld_weight=1.0,
                               space="normalized"))  # fmt: skip
    module.vae.pose_std.fill_(2.0)  # every dimension's error is halved, squared error / 4
    terms = module.loss_terms(out, x, step=0)
    assert terms["mse"].item() == pytest.approx(7.5)
    assert terms["mse_root"].item() == pytest.approx(3.75)
    assert terms["loss"].item() == pytest.approx(2.0 * 7.5 + terms["kld"].item())


def test_kld_matches_the_closed_form_of_torch_distributions() -> None:
    gen = torch.Generator().manual_seed(0)
    mu = torch.randn(5, 7, generator=gen, dtype=torch.float64)
    logvar = torch.randn(5, 7, generator=gen, dtype=torch.float64)
    q = torch.distributions.Normal(mu, torch.exp(0.5 * logvar))
    p = torch.distributions.Normal(torch.zeros_like(mu), torch.ones_like(mu))
    expected = torch.distributions.kl_divergence(q, p).sum() / 5
    torch.testing.assert_close(kl_divergence(mu, logvar), expected)


def test_kl_warmup_ramps_beta_linearly() -> None:
    w = LossWeights(kld_weight=0.01, kl_warmup_steps=100)
    assert [w.beta(s) for s in (0, 50, 100, 500)] == pytest.approx([0.0, 0.005, 0.01, 0.01])
    assert LossWeights().beta(0) == 0.1


def test_schedule_is_constant_then_linear_as_the_original() -> None:
    s = Schedule(interval="epoch", constant=500, total=1000)
    assert s.factor(0) == 1.0 and s.factor(500) == 1.0
    assert s.factor(501) == pytest.approx(1 - 1 / 501)
    assert s.factor(999) == pytest.approx(0.004, abs=1e-4)  # reference §1.6: about 0.004
    with pytest.raises(ValueError, match="constant <= total"):
        Schedule(constant=10, total=5)


def test_window_curriculum_crops_contiguous_subwindows() -> None:
    module = _module(window_curriculum=[[0, 3], [5, 6]])
    assert module.current_window(0, 6) == 3
    assert module.current_window(4, 6) == 3
    assert module.current_window(5, 6) == 6
    x = torch.arange(2 * 6 * 12, dtype=torch.float32).reshape(2, 6, 12)
    torch.manual_seed(0)
    crop = module._crop(x, 3)
    assert crop.shape == (2, 3, 12)
    for i in range(2):
        start = int(crop[i, 0, 0].item() - x[i, 0, 0].item()) // 12
        torch.testing.assert_close(crop[i], x[i, start : start + 3])
    with pytest.raises(ValueError, match=r"window 9 is longer than the training windows "
                                         r"\(vae.model.window = 6"):  # fmt: skip
        _module(window_curriculum=[[0, 3], [4, 9]])  # refused when built, before any training
    with pytest.raises(ValueError, match="longer than the training windows"):
        _module(window_curriculum=[[0, 3]]).current_window(0, 2)
    with pytest.raises(ValueError, match="from_step must increase"):
        _module(window_curriculum=[[5, 3], [5, 6]])
    with pytest.raises(ValueError, match="lr_scale > 0"):
        _module(window_curriculum=[[0, 3, 0.0]])


def test_curriculum_lr_scale_multiplies_the_schedule() -> None:
    module = _module(window_curriculum=[[0, 3], [10, 6, 0.25]],
                     schedule=dict(interval="step", constant=15, total=20))  # fmt: skip
    assert module.lr_factor(9) == 1.0
    assert module.lr_factor(10) == 0.25
    assert module.lr_factor(18) == pytest.approx(0.25 * (1 - 3 / 6))


def test_nan_batch_fails_with_a_clear_message() -> None:
    module = _module()
    x = torch.zeros(2, 6, 12)
    x[1, 2, 3] = float("nan")
    with pytest.raises(ValueError, match="NaN or infinite"):
        module.training_step({"rot6d": x}, 0)


def test_misspelled_model_key_is_rejected() -> None:
    with pytest.raises(TypeError, match="latent_dimm"):
        VAELitModule(model={**TINY, "latent_dimm": 3})


def test_initial_frame_term_anchors_the_predicted_first_frame() -> None:
    out, x = _hand_case()
    out = VAEOutput(recon=out.recon, mu=out.mu, logvar=out.logvar, z=out.z,
                    initial=torch.full((2, 12), 0.5, dtype=torch.float64))  # fmt: skip
    base = _module().loss_terms(out, x, step=0)
    assert "mse_initial" not in base  # off by default (the paper's loss)
    terms = _module(loss=dict(initial_weight=2.0)).loss_terms(out, x, step=0)
    assert terms["mse_initial"].item() == pytest.approx(2 * 12 * 0.25 / 2)
    assert terms["loss"].item() == pytest.approx(base["loss"].item() + 2.0 * 3.0)
