"""MEVA and its parts at tiny sizes: encoder switches, the regressor, freezing, the ablations'
switches, outputs, bad input; the paper-size parameter counts of MEVA_REFERENCE §3.10."""

from __future__ import annotations

import math

import pytest
import torch
from torch import nn

from meva.geometry.body import BodyModel
from meva.geometry.rotations import rot6d_to_rotmat, rotmat_to_aa, rotmat_to_rot6d
from meva.models.meva import MEVA, build_meva, orthonormal_6d
from meva.models.projection import camera_translation, project_to_crop
from meva.models.regressor import IterativeRegressor
from meva.models.temporal import TemporalEncoder
from meva.models.vae import MotionVAE

D = 12
W = 10
STE = {"hidden_size": 8, "num_layers": 2, "bidirectional": True, "activation": "tanh",
       "linear": True, "residual": True}  # fmt: skip
E_MOTION = {"hidden_size": 6, "num_layers": 2, "bidirectional": True, "activation": "tanh",
            "linear": True, "residual": False, "pooling": "mean"}  # fmt: skip
MRR = {"hidden_dim": 16, "n_iter": 3, "dropout": 0.5, "activation": "none", "head_gain": 0.01}


@pytest.fixture(scope="module")
def body() -> BodyModel:
    return BodyModel.builtin()


def _vae(initial_frame: str = "predicted") -> MotionVAE:
    torch.manual_seed(1)
    return MotionVAE(window=W, latent_dim=5, encoder_hidden=8, decoder_hidden=8, mlp_hidden=[8],
                     init_mlp_hidden=[8], initial_frame=initial_frame)  # fmt: skip


def _meva(body: BodyModel, initial_frame: str = "predicted", **switches) -> MEVA:
    options = {"use_ste": True, "use_mrr": True, "pretrained_vae": True, **switches}
    torch.manual_seed(0)
    return build_meva(D, _vae(initial_frame), body, W, encoder=STE, motion_encoder=E_MOTION,
                      regressor=MRR, init_mlp_hidden=4, **options)  # fmt: skip


def _features(n: int = 2, t: int = W) -> torch.Tensor:
    return torch.randn(n, t, D, generator=torch.Generator().manual_seed(5))


# ---------------------------------------------------------------------------- temporal encoder


def test_bidirectional_encoder_sees_the_future_and_unidirectional_does_not() -> None:
    x = _features()
    changed = x.clone()
    changed[:, -1] += 1.0  # only the last frame differs
    for bidirectional, future_matters in ((True, True), (False, False)):
        torch.manual_seed(0)
        enc = TemporalEncoder(D, D, hidden_size=4, bidirectional=bidirectional, activation="relu")
        first = (enc(x)[:, 0] - enc(changed)[:, 0]).abs().max().item()
        assert (first > 1e-6) == future_matters
        assert (enc(x)[:, -1] - enc(changed)[:, -1]).abs().max().item() > 1e-6


def test_encoder_residual_linear_activation_and_pooling() -> None:
    x = _features()
    enc = TemporalEncoder(D, D, hidden_size=4, residual=True, activation="tanh")
    nn.init.zeros_(enc.linear.weight)
    nn.init.zeros_(enc.linear.bias)
    assert torch.equal(enc(x), x)  # zero linear layer: the residual is all that is left
    gru_out, _ = enc.gru(x.transpose(0, 1))
    nn.init.eye_(enc.linear.weight[:, :8])
    expected = torch.tanh(gru_out.transpose(0, 1)) @ enc.linear.weight.T + x
    torch.testing.assert_close(enc(x), expected)
    pooled = TemporalEncoder(D, 3, hidden_size=4, residual=False, pooling="mean")
    per_frame = TemporalEncoder(D, 3, hidden_size=4, residual=False)
    per_frame.load_state_dict(pooled.state_dict())
    torch.testing.assert_close(pooled(x), per_frame(x).mean(dim=1))
    assert pooled(x).shape == (2, 3)


def test_encoder_rejects_inconsistent_switches_and_features() -> None:
    with pytest.raises(ValueError, match="residual=true"):
        TemporalEncoder(D, 5, residual=True)
    with pytest.raises(ValueError, match="needs linear=true"):
        TemporalEncoder(D, D, linear=False, activation="tanh")
    with pytest.raises(ValueError, match="activation"):
        TemporalEncoder(D, D, activation="gelu")
    with pytest.raises(ValueError, match="reads 12-d features, got 7-d"):
        TemporalEncoder(D, D, hidden_size=4)(torch.zeros(1, 3, 7))


# ---------------------------------------------------------------------------- regressor


def _naive_regressor(reg: IterativeRegressor, x, pose, shape, cam):
    """The concatenated form of the original: cat → fc1 → fc2 → heads, n_iter times."""
    for _ in range(reg.n_iter):
        h = reg.fc2(reg.fc1(torch.cat([x, pose, shape, cam], dim=1)))
        pose, shape, cam = pose + reg.decpose(h), shape + reg.decshape(h), cam + reg.deccam(h)
    return pose, shape, cam


def test_regressor_equals_the_concatenated_original_and_starts_near_its_init() -> None:
    torch.manual_seed(0)
    reg = IterativeRegressor(D, hidden_dim=16, dropout=0.5).double().eval()
    x = torch.randn(7, D, dtype=torch.float64)
    pose, shape, cam = (torch.randn(7, k, dtype=torch.float64) for k in (144, 10, 3))
    out = reg(x, pose, shape, cam)
    want = _naive_regressor(reg, x, pose, shape, cam)
    for got, expected in zip((out.pose, out.shape, out.cam), want, strict=True):
        torch.testing.assert_close(got, expected, rtol=1e-12, atol=1e-12)
    for head in (reg.decpose, reg.decshape, reg.deccam):  # xavier-uniform bound at gain 0.01
        fan_out, fan_in = head.weight.shape
        assert head.weight.abs().max() <= 0.01 * math.sqrt(6 / (fan_in + fan_out)) + 1e-12
    assert isinstance(reg.act1, nn.Identity)  # the original: no activation between fc1 and fc2


def test_regressor_switches_iterations_activation_and_frozen_pose() -> None:
    x, pose = torch.randn(4, D), torch.randn(4, 144)
    shape, cam = torch.zeros(10), torch.tensor([0.9, 0.0, 0.0])
    none = IterativeRegressor(D, hidden_dim=16, n_iter=0)(x, pose, shape, cam)
    assert torch.equal(none.pose, pose) and torch.equal(none.cam, cam.expand(4, 3))
    fixed = IterativeRegressor(D, hidden_dim=16, refine_pose=False).eval()
    out = fixed(x, pose, shape, cam)
    assert fixed.decpose is None and torch.equal(out.pose, pose)
    assert not torch.equal(out.cam, cam.expand(4, 3))
    relu = IterativeRegressor(D, hidden_dim=16, activation="relu")
    assert isinstance(relu.act1, nn.ReLU) and isinstance(relu.act2, nn.ReLU)
    with pytest.raises(ValueError, match="init_shape"):
        fixed(x, pose, torch.zeros(3, 10), cam)


# ---------------------------------------------------------------------------- MEVA


def test_outputs_are_consistent_per_frame_quantities(body) -> None:
    model = _meva(body).eval()
    out = model(_features())
    shapes = {"cam": (2, W, 3), "pose_6d": (2, W, 144), "rotmat": (2, W, 24, 3, 3),
              "pose_aa": (2, W, 24, 3), "shape": (2, W, 10), "joints3d": (2, W, 14, 3),
              "joints3d_smpl24": (2, W, 24, 3), "kp2d": (2, W, 14, 2),
              "vme_pose_6d": (2, W, 144), "motion_z": (2, 5)}  # fmt: skip
    assert {k: tuple(v.shape) for k, v in out.items()} == shapes
    rotmat = rot6d_to_rotmat(out["pose_6d"].reshape(2, W, 24, 6))
    torch.testing.assert_close(out["rotmat"], rotmat)
    torch.testing.assert_close(out["pose_aa"], rotmat_to_aa(rotmat))
    torch.testing.assert_close(out["joints3d"], body.common14(rotmat, out["shape"]))
    torch.testing.assert_close(out["joints3d_smpl24"], body.joints(rotmat, out["shape"]))
    torch.testing.assert_close(out["kp2d"], project_to_crop(out["joints3d"], out["cam"]))


def test_projection_is_the_weak_perspective_camera_of_the_reference() -> None:
    cam = torch.tensor([[0.8, 0.1, -0.2]], dtype=torch.float64)
    points = torch.tensor([[[0.3, -0.5, 0.05]]], dtype=torch.float64)
    t = camera_translation(cam)
    torch.testing.assert_close(t, torch.tensor([[0.1, -0.2, 2 * 5000 / (224 * 0.8 + 1e-9)]],
                                               dtype=torch.float64))  # fmt: skip
    p = points + t[:, None]
    expected = 5000 * p[..., :2] / p[..., 2:] / 112
    torch.testing.assert_close(project_to_crop(points, cam), expected)
    # Effectively weak perspective: x ≈ s (X + tx) within 0.1 % of the crop here.
    assert (expected - 0.8 * (points[..., :2] + cam[:, None, 1:])).abs().max() < 1e-3


def test_pretrained_vae_is_frozen_and_gets_no_gradient(body) -> None:
    model = _meva(body).train()
    assert not model.vae.training  # stays in eval mode under model.train()
    out = model(_features())
    (out["joints3d"].square().sum() + out["kp2d"].square().sum()).backward()
    assert all(not p.requires_grad and p.grad is None for p in model.vae.parameters())
    for part in (model.ste, model.motion_encoder, model.regressor):
        grads = [p.grad for p in part.parameters()]
        assert all(g is not None for g in grads) and sum(g.abs().sum() for g in grads) > 0


def test_no_pretrained_vae_trains_the_decoder_and_never_the_unused_encoder(body) -> None:
    model = _meva(body, pretrained_vae=False).train()
    assert model.vae.training
    out = model(_features())
    out["joints3d"].square().sum().backward()
    decoder = [model.vae.decoder_cell, model.vae.decoder_mlp, model.vae.decoder_out,
               model.vae.init_pose_mlp, model.vae.init_pose_out]  # fmt: skip
    for module in decoder:
        assert all(p.grad is not None and p.grad.abs().sum() > 0 for p in module.parameters())
    encoder = [model.vae.encoder_rnn, model.vae.encoder_mlp, model.vae.mu_head,
               model.vae.logvar_head]  # fmt: skip
    assert all(p.grad is None and not p.requires_grad for m in encoder for p in m.parameters())


def test_orthonormal_6d_keeps_the_rotation_and_makes_the_columns_exact() -> None:
    g = torch.Generator().manual_seed(3)
    raw = torch.randn(4, 144, generator=g)
    exact = orthonormal_6d(raw)
    cols = exact.reshape(4, 24, 2, 3)
    assert torch.allclose(cols.norm(dim=-1), torch.ones(4, 24, 2), atol=1e-5)
    assert torch.allclose((cols[..., 0, :] * cols[..., 1, :]).sum(-1), torch.zeros(4, 24),
                          atol=1e-5)  # fmt: skip
    # The same rotations as the raw 6D reads, and exact 6D passes through unchanged.
    assert torch.allclose(rot6d_to_rotmat(exact.reshape(4, 24, 6)),
                          rot6d_to_rotmat(raw.reshape(4, 24, 6)), atol=1e-5)  # fmt: skip
    assert torch.allclose(orthonormal_6d(exact), exact, atol=1e-5)
    assert not torch.allclose(exact, raw, atol=1e-2)


def test_vae_encoder_code_is_the_frozen_encoders_mu_of_the_coarse_poses(body) -> None:
    model = _meva(body, motion_code="vae_encoder").train()
    assert model.motion_encoder is None and model.motion_code_source == "vae_encoder"
    out = model(_features())
    assert out["coarse_pose_6d"].shape == (2, W, 144) and out["coarse_cam"].shape == (2, W, 3)
    mu = model.vae.encode(orthonormal_6d(out["coarse_pose_6d"]))[0]
    assert torch.allclose(out["motion_z"], mu, atol=1e-6)
    assert torch.allclose(out["vme_pose_6d"], model.decode_motion(mu, W), atol=1e-6)
    # The coarse regressor starts from the identity pose (a VAE without normalisation): with no
    # iterations its poses are the rest pose.
    rest = rotmat_to_rot6d(torch.eye(3).expand(24, 3, 3)).reshape(144)
    assert torch.allclose(model._coarse_start(), rest)
    # The VME's loss reaches the coarse regressor through the frozen encoder; the VAE stays fixed.
    out["vme_pose_6d"].square().sum().backward()
    grads = [p.grad for p in model.coarse_regressor.decpose.parameters()]
    assert all(g is not None and g.abs().sum() > 0 for g in grads)
    assert all(p.grad is None and not p.requires_grad for p in model.vae.parameters())


def test_vae_encoder_tuned_trains_the_encoder_and_never_the_decoder(body) -> None:
    model = _meva(body, motion_code="vae_encoder_tuned").train()
    assert model.motion_code_source == "vae_encoder_tuned" and not model.vae.training
    model(_features())["joints3d"].square().sum().backward()
    vae = model.vae
    for module in (vae.encoder_rnn, vae.encoder_mlp, vae.mu_head):
        assert all(p.requires_grad and p.grad is not None and p.grad.abs().sum() > 0
                   for p in module.parameters())  # fmt: skip
    frozen = [vae.logvar_head, vae.decoder_cell, vae.decoder_mlp, vae.decoder_out]
    assert all(p.grad is None and not p.requires_grad for m in frozen for p in m.parameters())
    paper = _meva(body)
    with pytest.raises(ValueError, match="tune_encoder"):
        MEVA(ste=paper.ste, motion_encoder=paper.motion_encoder, vae=paper.vae,
             regressor=paper.regressor, body=body, seqlen=W, tune_encoder=True)  # fmt: skip


def _fit_error(model: MEVA, z: torch.Tensor, target: torch.Tensor) -> float:
    with torch.no_grad():
        return float((model._centred_joints(model.decode_motion(z, W)) - target).square().mean())


def test_code_projection_fits_the_decoded_joints_to_the_poses_and_passes_the_gradient(
    body,
) -> None:
    model = _meva(body, motion_code="vae_encoder", code_projection={"steps": 60, "lr": 0.05})
    model.train()
    # A target the decoder can make exactly: the decoding of a known code. From a code off by
    # noise of the latent's size, the projection must close most of the gap in joint space.
    torch.manual_seed(3)
    z_true = torch.randn(3, 5)
    poses = model.decode_motion(z_true, W).detach()
    target = model._centred_joints(poses)
    start = (z_true + torch.randn(3, 5)).requires_grad_(True)
    refined = model.project_code(start, poses)
    before, after = _fit_error(model, start.detach(), target), _fit_error(model, refined, target)
    assert before > 0 and after < 0.2 * before
    # Straight-through: the gradient reaches the starting code unchanged; no parameter (the VAE's,
    # the regressors') gets one from the inner steps.
    weights = torch.randn(3, 5)
    (refined * weights).sum().backward()
    assert torch.allclose(start.grad, weights)
    assert all(p.grad is None for p in model.parameters())
    # The same refinement under no-grad and inference mode (validation runs in the latter).
    with torch.no_grad():
        no_grad = model.project_code(start.detach(), poses)
    with torch.inference_mode():
        inference = model.project_code(start.detach(), poses)
    assert torch.allclose(no_grad, refined.detach(), atol=1e-5)
    assert torch.allclose(inference, refined.detach(), atol=1e-5)


def test_code_projection_runs_in_forward_and_is_off_with_zero_steps(body) -> None:
    plain = _meva(body, motion_code="vae_encoder").eval()
    projected = _meva(body, motion_code="vae_encoder", code_projection={"steps": 5, "lr": 0.1})
    projected.eval()
    x = _features()
    with torch.no_grad():
        out, out_p = plain(x), projected(x)
    # Same weights (same seed): the coarse poses agree, the codes and the VME do not.
    assert torch.allclose(out["coarse_pose_6d"], out_p["coarse_pose_6d"])
    assert not torch.allclose(out["motion_z"], out_p["motion_z"], atol=1e-4)
    coarse = orthonormal_6d(out["coarse_pose_6d"])
    expected = projected.project_code(out["motion_z"], coarse)
    assert torch.allclose(out_p["motion_z"], expected, atol=1e-5)
    assert torch.allclose(out_p["vme_pose_6d"], projected.decode_motion(expected, W), atol=1e-5)
    # The projection fits the coarse poses' joints better than the encoder's μ it starts from.
    target = projected._centred_joints(coarse)
    assert _fit_error(projected, out_p["motion_z"], target) < _fit_error(
        projected, out["motion_z"], target
    )
    assert torch.equal(plain.project_code(out["motion_z"], coarse), out["motion_z"])


def test_code_projection_takes_its_training_steps_only_in_training_mode(body) -> None:
    """train_steps: the steps while training (cheaper), steps: in evaluation; the same weights
    give exactly the refinement of a model with that many steps."""
    cheap = _meva(body, motion_code="vae_encoder",
                  code_projection={"steps": 5, "lr": 0.1, "train_steps": 1})  # fmt: skip
    one = _meva(body, motion_code="vae_encoder", code_projection={"steps": 1, "lr": 0.1})
    five = _meva(body, motion_code="vae_encoder", code_projection={"steps": 5, "lr": 0.1})
    torch.manual_seed(4)
    start = torch.randn(2, 5)
    poses = orthonormal_6d(torch.randn(2, W, 144))
    cheap.train(), one.train()
    trained = cheap.project_code(start, poses)
    assert torch.equal(trained, one.project_code(start, poses))
    cheap.eval(), five.eval()
    evaluated = cheap.project_code(start, poses)
    assert torch.equal(evaluated, five.project_code(start, poses))
    assert not torch.allclose(trained, evaluated, atol=1e-4)
    off = _meva(body, motion_code="vae_encoder",
                code_projection={"steps": 5, "lr": 0.1, "train_steps": 0}).train()  # fmt: skip
    assert torch.equal(off.project_code(start, poses), start)
    assert not torch.equal(off.eval().project_code(start, poses), start)


def test_code_projection_takes_its_validation_steps_only_while_validating(body) -> None:
    """validation_steps: the steps of the checkpoint-selection passes (the video stage sets
    ``validating``); evaluation still takes ``steps``, and training ``train_steps``."""
    model = _meva(body, motion_code="vae_encoder",
                  code_projection={"steps": 5, "lr": 0.1, "train_steps": 0,
                                   "validation_steps": 1})  # fmt: skip
    one = _meva(body, motion_code="vae_encoder", code_projection={"steps": 1, "lr": 0.1})
    five = _meva(body, motion_code="vae_encoder", code_projection={"steps": 5, "lr": 0.1})
    torch.manual_seed(5)
    start = torch.randn(2, 5)
    poses = orthonormal_6d(torch.randn(2, W, 144))
    model.eval(), one.eval(), five.eval()
    assert not model.validating
    assert torch.equal(model.project_code(start, poses), five.project_code(start, poses))
    model.validating = True
    assert torch.equal(model.project_code(start, poses), one.project_code(start, poses))
    assert not torch.equal(model.project_code(start, poses), five.project_code(start, poses))
    model.train()  # training mode wins: train_steps = 0
    assert torch.equal(model.project_code(start, poses), start)
    with pytest.raises(ValueError, match="validation_steps=2 needs steps > 0"):
        _meva(body, motion_code="vae_encoder",
              code_projection={"steps": 0, "validation_steps": 2})  # fmt: skip
    with pytest.raises(ValueError, match="validation_steps: expected an int"):
        _meva(body, motion_code="vae_encoder",
              code_projection={"steps": 2, "validation_steps": 1.5})  # fmt: skip


def test_code_projection_refuses_e_motion_and_bad_settings(body) -> None:
    with pytest.raises(ValueError, match="only a MEVA whose code is the VAE encoder"):
        _meva(body, code_projection={"steps": 5, "lr": 0.1})
    with pytest.raises(ValueError, match="steps: expected an int"):
        _meva(body, motion_code="vae_encoder", code_projection={"steps": -1, "lr": 0.1})
    with pytest.raises(ValueError, match="lr: expected > 0"):
        _meva(body, motion_code="vae_encoder", code_projection={"steps": 2, "lr": 0.0})
    with pytest.raises(TypeError, match="unexpected key"):
        _meva(body, motion_code="vae_encoder", code_projection={"steps": 2, "rate": 0.1})
    with pytest.raises(ValueError, match="train_steps: expected an int"):
        _meva(body, motion_code="vae_encoder", code_projection={"steps": 2, "train_steps": -1})
    with pytest.raises(ValueError, match="train_steps=3 needs steps > 0"):
        _meva(body, motion_code="vae_encoder", code_projection={"steps": 0, "train_steps": 3})


def test_vae_encoder_code_refuses_a_fresh_vae_and_latent_init(body) -> None:
    with pytest.raises(ValueError, match="pretrained_vae=True"):
        _meva(body, motion_code="vae_encoder", pretrained_vae=False)
    with pytest.raises(ValueError, match="code_affine"):
        _meva(body, motion_code="vae_encoder", code_affine=True)
    with pytest.raises(ValueError, match="motion_code: expected one of"):
        _meva(body, motion_code="gru")


def test_no_ste_feeds_the_raw_features_to_e_motion_and_mrr(body) -> None:
    model = _meva(body, use_ste=False).eval()
    assert model.ste is None and not model.use_ste
    seen: dict[str, torch.Tensor] = {}
    model.motion_encoder.register_forward_hook(lambda m, a, o: seen.update(emotion=a[0]))
    model.regressor.register_forward_hook(lambda m, a, o: seen.update(mrr=a[0]))
    x = _features()
    model(x)
    assert torch.equal(seen["emotion"], x)
    assert torch.equal(seen["mrr"], x.reshape(-1, D))
    with_ste = _meva(body).eval()
    with_ste.regressor.register_forward_hook(lambda m, a, o: seen.update(mrr=a[0]))
    with_ste(x)
    assert not torch.equal(seen["mrr"], x.reshape(-1, D))


def test_vme_only_returns_the_vme_pose_unchanged_with_shape_and_camera_heads(body) -> None:
    model = _meva(body, use_mrr=False).eval()
    assert model.regressor.decpose is None and not model.use_mrr
    out = model(_features())
    assert torch.equal(out["pose_6d"], out["vme_pose_6d"])
    assert not torch.equal(out["cam"], model.mean_cam.expand(2, W, 3))  # the camera head acts
    full = _meva(body).eval()
    full_out = full(_features())
    assert not torch.equal(full_out["pose_6d"], full_out["vme_pose_6d"])  # MRR refines


def test_vaerec_gets_a_trainable_first_frame_mlp_and_vaerecv2_none(body) -> None:
    v1 = _meva(body, initial_frame="given").train()
    assert v1.init_mlp is not None and v1.init_mlp[0].out_features == 4
    v1(_features())["joints3d"].sum().backward()
    assert all(p.grad is not None for p in v1.init_mlp.parameters())
    assert _meva(body).init_mlp is None


def test_mean_parameters_initialise_the_regressor(body) -> None:
    model = _meva(body)
    shape, cam = torch.linspace(-1, 1, 10), torch.tensor([1.1, 0.05, -0.02])
    model.set_mean_parameters(shape, cam)
    model.regressor.n_iter = 0  # no refinement: the outputs are the initial values
    out = model(_features())
    assert torch.equal(out["shape"], shape.expand(2, W, 10))
    assert torch.equal(out["cam"], cam.expand(2, W, 3))
    assert torch.equal(out["pose_6d"], out["vme_pose_6d"])
    with pytest.raises(ValueError, match="scale > 0"):
        model.set_mean_parameters(shape, torch.tensor([0.0, 0.0, 0.0]))
    assert "mean_shape" in model.state_dict() and "mean_cam" in model.state_dict()


def test_bad_windows_and_features_fail_with_what_to_run(body) -> None:
    model = _meva(body)
    with pytest.raises(ValueError, match=r"longer than the VAE's window W=10.*stage=vae"):
        model(_features(t=W + 1))
    with pytest.raises(ValueError, match="built for 12-d features, got 7-d"):
        model(torch.zeros(1, 5, 7))
    with pytest.raises(ValueError, match=r"model.seqlen=11 .* W=10"):
        build_meva(D, _vae(), body, W + 1, True, True, True, STE, E_MOTION, MRR)
    with pytest.raises(ValueError, match="latent size 5"):
        bad = {**E_MOTION, "pooling": "none"}
        build_meva(D, _vae(), body, W, True, True, True, STE, bad, MRR)
    with pytest.raises(TypeError, match="hidden_sise"):
        build_meva(D, _vae(), body, W, True, True, True, {**STE, "hidden_sise": 3}, E_MOTION, MRR)


def test_a_shorter_window_decodes_the_first_frames_of_the_motion(body) -> None:
    model = _meva(body).eval()
    z = torch.randn(3, 5)
    torch.testing.assert_close(model.decode_motion(z, 4), model.decode_motion(z, W)[:, :4])


def test_paper_sizes_match_the_reference_parameter_counts(body) -> None:
    vae = MotionVAE(initial_frame="given")  # the paper's sizes
    enc = {**STE, "hidden_size": 1024}
    emo = {**E_MOTION, "hidden_size": 512}
    model = build_meva(2048, vae, body, 90, True, True, True, enc, emo, {**MRR, "hidden_dim": 1024})

    def millions(module: nn.Module) -> float:
        return round(sum(p.numel() for p in module.parameters()) / 1e6, 2)

    assert millions(model.ste) == 41.97  # MEVA_REFERENCE §3.10
    assert millions(model.motion_encoder) == 13.12
    assert millions(model.init_mlp) == 0.17
    assert millions(model.regressor) == 3.47
    trainable = sum(p.numel() for p in model.parameters() if p.requires_grad)
    assert round(trainable / 1e6, 1) == 58.7


@pytest.mark.parametrize("bidirectional", [True, False])
def test_fused_training_path_equals_nn_gru(bidirectional) -> None:
    torch.manual_seed(0)
    enc = TemporalEncoder(D, D, hidden_size=5, num_layers=2, bidirectional=bidirectional).double()
    x = torch.randn(3, 7, D, dtype=torch.float64, requires_grad=True)
    fused = enc(x)  # gradients enabled: the fused scan
    with torch.no_grad():
        reference = enc(x)  # nn.GRU
    torch.testing.assert_close(fused, reference, rtol=1e-10, atol=1e-12)
    weights = torch.randn_like(fused)
    grads = torch.autograd.grad((fused * weights).sum(), [x, *enc.gru.parameters()])
    y, _ = enc.gru(x.transpose(0, 1))  # autograd through nn.GRU itself
    out = enc.linear(enc.activation(y)).transpose(0, 1) + x
    expected = torch.autograd.grad((out * weights).sum(), [x, *enc.gru.parameters()])
    for got, want in zip(grads, expected, strict=True):
        torch.testing.assert_close(got, want, rtol=1e-9, atol=1e-11)
