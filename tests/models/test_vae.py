"""MotionVAE: sizes at the paper's configuration, agreement with a plain per-step reference,
exact gradients of the fused recurrences, and the VAErec / VAErecV2 switch."""

from __future__ import annotations

import pytest
import torch
from torch import nn

from meva.models.vae import MotionVAE, _AutoregressiveDecode, _GRUInputScan, _GRUScan


def _count(model: nn.Module) -> int:
    return sum(p.numel() for p in model.parameters())


def test_paper_sizes_parameter_counts() -> None:
    # Reference §1.3-1.4: VAErec about 5.11 M, VAErecV2 about 6.24 M (counted by hand: encoder
    # GRU 617,472 + MLP 1,050,112 + heads 525,312 + decoder cell 1,797,120 + MLP 1,050,112 +
    # output 73,872 = 5,114,000; V2 adds 1,050,112 + 73,872).
    assert _count(MotionVAE(initial_frame="given")) == 5_114_000
    assert _count(MotionVAE(initial_frame="predicted")) == 6_237_984


def _reference_forward(model: MotionVAE, x: torch.Tensor, z: torch.Tensor) -> tuple:
    """Plain torch: nn.GRU encoder, nn.GRUCell loop decoder on [x_prev, z], same weights."""
    xm = model.to_model_space(x).transpose(0, 1)
    out, _ = model.encoder_rnn(xm)
    h = model.encoder_mlp(out.mean(0))
    mu, logvar = model.mu_head(h), model.logvar_head(h)
    given = model.initial_frame == "given"
    prev = xm[0] if given else model.init_pose_out(model.init_pose_mlp(z))
    if model.decoder_initial_hidden == "latent":
        hidden = torch.tanh(model.decoder_init_hidden(z))
    else:
        hidden = x.new_zeros(x.shape[0], model.decoder_cell.hidden_size)
    frames = []
    time = model.time_features(x.shape[1], x) if model.decoder_time_periods else None
    for t in range(x.shape[1]):
        inputs = [prev, z] if time is None else [prev, z, time[t].expand(x.shape[0], -1)]
        hidden = model.decoder_cell(torch.cat(inputs, dim=1), hidden)
        step = model.decoder_out(model.decoder_mlp(hidden))
        prev = prev + step if model.delta_decoding else step
        frames.append(prev)
    return model.from_model_space(torch.stack(frames, dim=1)), mu, logvar


def _tiny(**overrides) -> MotionVAE:
    args = dict(pose_dim=12, window=7, latent_dim=5, encoder_hidden=8, decoder_hidden=6,
                mlp_hidden=(9, 4), init_mlp_hidden=(7,))  # fmt: skip
    args.update(overrides)
    torch.manual_seed(0)
    return MotionVAE(**args).double()


@pytest.mark.parametrize(
    ("initial_frame", "delta", "normalize", "hidden", "periods"),
    [("given", False, False, "zeros", ()), ("predicted", False, False, "zeros", ()),
     ("given", True, True, "latent", (5.0,)), ("predicted", True, False, "latent", ()),
     ("predicted", False, True, "zeros", (3.0, 8.0)), ("predicted", True, True, "latent", ())],
)  # fmt: skip
def test_matches_plain_reference_values_and_gradients(
    initial_frame, delta, normalize, hidden, periods
) -> None:
    model = _tiny(initial_frame=initial_frame, delta_decoding=delta, normalize=normalize,
                  decoder_initial_hidden=hidden, decoder_time_periods=periods)  # fmt: skip
    if normalize:
        model.set_normalization(torch.linspace(-0.5, 0.5, 12), torch.linspace(0.2, 2.0, 12))
    x = torch.randn(3, 7, 12, dtype=torch.float64)
    z = torch.randn(3, 5, dtype=torch.float64)

    mu, logvar = model.encode(x)
    first = x[:, 0] if initial_frame == "given" else None
    recon = model.decode(z, first_frame=first)
    ref_recon, ref_mu, ref_logvar = _reference_forward(model, x, z)
    torch.testing.assert_close(mu, ref_mu, rtol=1e-12, atol=1e-12)
    torch.testing.assert_close(logvar, ref_logvar, rtol=1e-12, atol=1e-12)
    torch.testing.assert_close(recon, ref_recon, rtol=1e-12, atol=1e-12)

    weights = torch.randn_like(recon)
    loss = (recon * weights).sum() + (mu * 0.3 + logvar * 0.7).sum()
    grads = torch.autograd.grad(loss, list(model.parameters()))
    ref_loss = (ref_recon * weights).sum() + (ref_mu * 0.3 + ref_logvar * 0.7).sum()
    ref_grads = torch.autograd.grad(ref_loss, list(model.parameters()))
    for (name, _), g, rg in zip(model.named_parameters(), grads, ref_grads, strict=True):
        torch.testing.assert_close(g, rg, rtol=1e-10, atol=1e-12, msg=name)


def test_fused_functions_pass_gradcheck() -> None:
    gen = torch.Generator().manual_seed(1)

    def rnd(*shape: int) -> torch.Tensor:
        return (0.5 * torch.randn(*shape, generator=gen, dtype=torch.float64)).requires_grad_()

    gi, w_hh, b_hh = rnd(2, 5, 3, 12), rnd(2, 12, 4), rnd(2, 12)
    assert torch.autograd.gradcheck(_GRUScan.apply, (gi, w_hh, b_hh))
    xs, w_ih, b_ih = rnd(2, 5, 3, 6), rnd(2, 12, 6), rnd(2, 12)  # projections inside
    assert torch.autograd.gradcheck(_GRUInputScan.apply, (xs, w_ih, b_ih, w_hh, b_hh))

    B, P, H, K = 2, 3, 4, 5
    args = (rnd(B, P), rnd(B, 3 * H), rnd(B, H), rnd(3 * H, P), rnd(3 * H, H), rnd(3 * H),
            rnd(P, K), rnd(P))  # fmt: skip
    mlp = (rnd(6, H), rnd(6), rnd(K, 6), rnd(K))
    for delta in (False, True):
        fn = lambda *a, d=delta: _AutoregressiveDecode.apply(*a[:8], 6, d, *a[8:])  # noqa: E731
        assert torch.autograd.gradcheck(fn, (*args, *mlp))
    per_step = (args[0], rnd(6, B, 3 * H), *args[2:])  # time-varying input projection
    fn = lambda *a: _AutoregressiveDecode.apply(*a[:8], 6, True, *a[8:])  # noqa: E731
    assert torch.autograd.gradcheck(fn, (*per_step, *mlp))


def test_eval_mode_uses_mu_and_training_mode_samples() -> None:
    model = _tiny()
    x = torch.randn(2, 7, 12, dtype=torch.float64)
    model.eval()
    out = model(x)
    torch.testing.assert_close(out.z, out.mu)
    model.train()
    torch.manual_seed(3)
    out = model(x)
    assert (out.z - out.mu).abs().max() > 1e-3


def test_decode_length_and_first_frame_contract() -> None:
    v1, v2 = _tiny(initial_frame="given"), _tiny(initial_frame="predicted")
    z = torch.zeros(4, 5, dtype=torch.float64)
    assert v2.decode(z).shape == (4, 7, 12)
    assert v2.decode(z, steps=3).shape == (4, 3, 12)
    with pytest.raises(ValueError, match="needs a \\(4, 12\\) first frame"):
        v1.decode(z)
    with pytest.raises(ValueError, match="predicts its first frame"):
        v2.decode(z, first_frame=torch.zeros(4, 12, dtype=torch.float64))
    with pytest.raises(ValueError, match=r"x: expected a \(B, T, 12\)"):
        v2.encode(torch.zeros(4, 7, 11, dtype=torch.float64))


def test_bad_constructor_arguments_are_named() -> None:
    with pytest.raises(ValueError, match="initial_frame"):
        MotionVAE(initial_frame="first")
    with pytest.raises(ValueError, match="encoder_hidden: expected an even size"):
        MotionVAE(encoder_hidden=511)
    with pytest.raises(ValueError, match="latent_dim"):
        MotionVAE(latent_dim=0)
    with pytest.raises(ValueError, match="decoder_initial_hidden"):
        MotionVAE(decoder_initial_hidden="random")
    with pytest.raises(ValueError, match="decoder_time_periods"):
        MotionVAE(decoder_time_periods=[30, 0])
    with pytest.raises(ValueError, match="set_normalization"):
        MotionVAE().set_normalization(torch.zeros(144), torch.zeros(144))
