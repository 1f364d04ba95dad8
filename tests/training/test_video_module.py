"""Sequence-level prediction (all windows batched, stitched) and the optimiser's parameter set."""

from __future__ import annotations

import contextlib
import itertools
import math

import pytest
import torch

from meva.evaluation.filters import make_filter
from meva.evaluation.protocol import Protocol
from meva.geometry.body import BodyModel
from meva.geometry.rotations import rot6d_to_rotmat
from meva.models.meva import build_meva
from meva.models.vae import MotionVAE
from meva.models.vibe import build_vibe
from meva.training.video_losses import VideoLoss
from meva.training.video_module import VideoLitModule, predict_sequence, sequence_outputs

D, W = 12, 10
ENC = {"hidden_size": 8, "num_layers": 2, "bidirectional": True, "activation": "tanh",
       "linear": True, "residual": True}  # fmt: skip
EMO = {**ENC, "hidden_size": 6, "residual": False, "pooling": "mean"}
MRR = {"hidden_dim": 16, "n_iter": 3, "dropout": 0.5, "activation": "none", "head_gain": 0.01}


@pytest.fixture(scope="module")
def body() -> BodyModel:
    return BodyModel.builtin()


def _meva(body, motion_code: str = "e_motion"):
    torch.manual_seed(0)
    vae = MotionVAE(window=W, latent_dim=5, encoder_hidden=8, decoder_hidden=8, mlp_hidden=[8],
                    init_mlp_hidden=[8])  # fmt: skip
    return build_meva(D, vae, body, W, True, True, True, ENC, EMO, MRR,
                      motion_code=motion_code).eval()  # fmt: skip


def test_predict_sequence_batches_windows_like_one_window_at_a_time(body) -> None:
    model = _meva(body)
    features = torch.randn(37, D, generator=torch.Generator().manual_seed(3))
    batched = predict_sequence(model, features, W, 0, "none", chunk_size=2)
    # seam none: windows at 0, 10, 20 and the end-aligned 27; each frame from one window.
    with torch.no_grad():
        pieces = [model(features[s : s + W][None], with_smpl24=False)["pose_6d"][0]
                  for s in (0, 10, 20, 27)]  # fmt: skip
    expected = torch.cat([pieces[0], pieces[1], pieces[2], pieces[3][3:]])
    torch.testing.assert_close(batched["pose_6d"], expected, rtol=1e-5, atol=1e-6)
    assert batched["shape"].shape == (37, 10) and batched["cam"].shape == (37, 3)
    short = predict_sequence(model, features[:4], W, 0, "none", chunk_size=2)  # padded, cropped
    assert short["pose_6d"].shape == (4, 144)


def test_sequence_outputs_apply_the_post_filter_before_the_body(body) -> None:
    model = _meva(body)
    stitched = predict_sequence(model, torch.randn(25, D), W, 4, "cut", chunk_size=8)
    plain = sequence_outputs(body, stitched)
    torch.testing.assert_close(
        plain["rotmat"], rot6d_to_rotmat(stitched["pose_6d"].reshape(25, 24, 6))
    )
    torch.testing.assert_close(plain["joints3d"], body.common14(plain["rotmat"], stitched["shape"]))
    smoothed = sequence_outputs(body, stitched, make_filter("average"))
    torch.testing.assert_close(smoothed["rotmat"], make_filter("average")(plain["rotmat"]))
    assert not torch.allclose(smoothed["joints3d"], plain["joints3d"])
    assert sequence_outputs(body, stitched, with_vertices=True)["vertices"].shape[:2] == (25, 3504)


def test_optimiser_holds_exactly_the_trainable_parameters(body) -> None:
    model = _meva(body)
    module = VideoLitModule(model, VideoLoss(), Protocol(window=W, overlap=0, seam="none"))
    opt = module.configure_optimizers()["optimizer"]
    in_opt = {id(p) for group in opt.param_groups for p in group["params"]}
    trainable = {id(p) for p in model.parameters() if p.requires_grad}
    assert in_opt == trainable
    assert not any(id(p) in in_opt for p in model.vae.parameters())
    vibe = build_vibe(D, body, 8, {**ENC, "bidirectional": False, "activation": "relu"}, MRR,
                      {"enabled": True, "hidden_size": 8, "num_layers": 1, "attention_size": 8,
                       "attention_layers": 1, "attention_dropout": 0.0})  # fmt: skip
    vibe_module = VideoLitModule(vibe, VideoLoss(), Protocol(window=8, overlap=0, seam="none"))
    assert not vibe_module.automatic_optimization
    (gen, disc), _ = vibe_module.configure_optimizers()
    disc_ids = {id(p) for p in vibe.discriminator.parameters()}
    assert {id(p) for g in disc.param_groups for p in g["params"]} == disc_ids
    assert not disc_ids & {id(p) for g in gen.param_groups for p in g["params"]}
    with pytest.raises(ValueError, match="lr_factor"):
        VideoLitModule(model, VideoLoss(), Protocol(window=W, overlap=0), lr_factor=2.0)


def _latent_batch(model, n: int = 4) -> dict[str, torch.Tensor]:
    """A training batch of ``n`` windows; windows 0 and 2 have SMPL labels in every frame,
    window 1 in all but one, window 3 none."""
    g = torch.Generator().manual_seed(5)
    w_smpl = torch.zeros(n, W)
    w_smpl[[0, 2]] = 1.0
    w_smpl[1, 1:] = 1.0
    return {"features": torch.randn(n, W, D, generator=g),
            "kp2d": torch.cat([torch.rand(n, W, 14, 2, generator=g), torch.ones(n, W, 14, 1)], -1),
            "joints3d": torch.randn(n, W, 14, 3, generator=g) * 0.2,
            "pose": torch.randn(n, W, 72, generator=g) * 0.3,
            "betas": torch.zeros(n, W, 10), "w_smpl": w_smpl, "w_3d": torch.ones(n, W)}  # fmt: skip


def _with_and_without(model, batch, **weights):
    """The generator loss of ``model`` on ``batch`` without and with the extra terms
    ``weights`` (the same dropout draws): (plain total, total, terms)."""
    protocol = Protocol(window=W, overlap=0, seam="none")
    torch.manual_seed(1)
    base, _ = VideoLitModule(model, VideoLoss(), protocol)._generator_loss(batch)
    torch.manual_seed(1)
    total, terms = VideoLitModule(model, VideoLoss(), protocol, **weights)._generator_loss(batch)
    return base, total, terms


def test_latent_matching_pulls_e_motion_to_the_frozen_encoders_mu(body) -> None:
    """w_latent adds w · mean (z − μ)² over the fully labelled windows; only E_motion (and the
    STE under it) gets its gradient, never the VAE."""
    from meva.geometry.rotations import aa_to_rot6d

    model = _meva(body).train()
    batch = _latent_batch(model)
    protocol = Protocol(window=W, overlap=0, seam="none")
    matched = VideoLitModule(model, VideoLoss(), protocol, w_latent=2.0)
    base, total, terms = _with_and_without(model, batch, w_latent=2.0)
    with torch.no_grad():
        rot6d = aa_to_rot6d(batch["pose"][[0, 2]].reshape(2, W, 24, 3)).reshape(2, W, 144)
        mu = model.vae.encode(rot6d)[0]
        step = model.ste(batch["features"][[0, 2]])
        z = model.motion_code(step)
    expected = (z - mu).pow(2).mean()
    assert terms["latent"].item() == pytest.approx(expected.item(), rel=1e-5)
    assert (total - base).item() == pytest.approx(2.0 * expected.item(), rel=1e-4)
    model.zero_grad()
    matched._latent_term(model(batch["features"]), batch).backward()
    assert model.motion_encoder.linear.weight.grad.abs().sum() > 0
    assert all(p.grad is None for p in model.vae.parameters())
    assert all(p.grad is None or not p.grad.any() for p in model.regressor.parameters())
    # No labelled window: the term is 0 and keeps the graph.
    batch["w_smpl"].zero_()
    _, terms = matched._generator_loss(batch)
    assert terms["latent"].item() == 0.0


def test_latent_matching_needs_a_pretrained_vae(body) -> None:
    model = _meva(body)
    protocol = Protocol(window=W, overlap=0, seam="none")
    with pytest.raises(ValueError, match=r"w_latent: expected a weight ≥ 0"):
        VideoLitModule(model, VideoLoss(), protocol, w_latent=-1.0)
    model.pretrained_vae = False
    with pytest.raises(ValueError, match="trains its VAE from scratch"):
        VideoLitModule(model, VideoLoss(), protocol, w_latent=1.0)
    VideoLitModule(model, VideoLoss(), protocol, w_latent=0.0)  # off: anything goes


def test_vme_motion_term_is_the_within_window_motion_error_of_the_vme(body) -> None:
    """w_vme_motion adds w · mean ‖(p − p̄) − (g − ḡ)‖² of the VME joints on fully 3D-labelled
    windows: 0 for a VME whose motion is the ground truth's up to a constant pose offset."""
    from meva.training.video_losses import window_motion_loss

    model = _meva(body).train()
    batch = _latent_batch(model)
    batch["w_3d"][3, 4] = 0.0  # window 3 loses one 3D frame: not scored
    protocol = Protocol(window=W, overlap=0, seam="none")
    module = VideoLitModule(model, VideoLoss(), protocol, w_vme_motion=3.0)
    pred = model(batch["features"], with_smpl24=False)
    term = module._vme_motion_term(pred, batch)
    vme = body.common14(rot6d_to_rotmat(pred["vme_pose_6d"].reshape(4, W, 24, 6)), pred["shape"])
    p = vme[:3] - vme[:3, :, 2:4].mean(-2, keepdim=True)
    g = batch["joints3d"][:3] - batch["joints3d"][:3, :, 2:4].mean(-2, keepdim=True)
    expected = ((p - p.mean(1, keepdim=True)) - (g - g.mean(1, keepdim=True))).pow(2).mean()
    assert term.item() == pytest.approx(expected.item(), rel=1e-5)
    shifted = g + torch.tensor([0.1, -0.2, 0.05])  # a pose offset: no motion error
    w = torch.ones(3, W)
    assert window_motion_loss(shifted, g, w).item() == pytest.approx(0.0, abs=1e-12)
    torch.manual_seed(2)
    _, terms = module._generator_loss(batch)
    assert "vme_motion" in terms and terms["vme_motion"] > 0
    model.zero_grad()
    term.backward()
    assert model.motion_encoder.linear.weight.grad.abs().sum() > 0  # it trains E_motion
    assert all(p.grad is None or not p.grad.any() for p in model.regressor.parameters())
    with pytest.raises(ValueError, match="w_vme_motion: expected a weight"):
        VideoLitModule(model, VideoLoss(), protocol, w_vme_motion=-1)


def test_latent_init_starts_e_motion_with_the_spread_of_the_vaes_mu(body) -> None:
    """model.latent_init=vae_mu: on the training windows, the codes before any step have the
    per-dimension mean and std of the frozen VAE's μ of those windows."""
    import numpy as np

    from meva.training.latent_init import init_code_affine, labelled_training_windows
    from meva.video.dataset import VideoDatasetPart, VideoSequence

    torch.manual_seed(0)
    vae = MotionVAE(window=W, latent_dim=5, encoder_hidden=8, decoder_hidden=8, mlp_hidden=[8],
                    init_mlp_hidden=[8])  # fmt: skip
    model = build_meva(D, vae, body, W, True, True, True, ENC, EMO, MRR, code_affine=True)
    rng = np.random.default_rng(0)

    def seq(i: int, w_smpl: float) -> VideoSequence:
        T = 35
        return VideoSequence(
            name=f"s{i}", dataset="d", fps=30.0,
            features=rng.normal(size=(T, D)).astype(np.float32),
            kp2d=np.zeros((T, 14, 3), np.float32), w_smpl=np.full(T, w_smpl, np.float32),
            w_3d=np.ones(T, np.float32), valid=np.ones(T, bool),
            joints3d=np.zeros((T, 14, 3), np.float32),
            pose=(0.3 * rng.normal(size=(T, 72))).astype(np.float32),
            betas=np.zeros((T, 10), np.float32),
        )  # fmt: skip

    parts = {"d": VideoDatasetPart("d", [seq(i, 1.0) for i in range(6)] + [seq(9, 0.0)], 10)}
    features, rot6d = labelled_training_windows(parts, W)
    assert features.shape == (6 * 3, W, D) and rot6d.shape == (18, W, 144)  # not the w_smpl=0
    before = model.motion_code(model.ste(features)).detach()
    init_code_affine(model, parts)
    with torch.no_grad():
        z = model.motion_code(model.ste(features))
        mu = model.vae.encode(rot6d)[0]
    assert not torch.allclose(before.std(0), mu.std(0), rtol=0.1)  # PyTorch's init: another spread
    torch.testing.assert_close(z.mean(0), mu.mean(0), atol=1e-5, rtol=1e-5)
    torch.testing.assert_close(z.std(0), mu.std(0), atol=1e-5, rtol=1e-4)
    # The map is part of the model's state (saved with it) and off unless asked for.
    assert {"code_shift", "code_scale"} <= set(model.state_dict())
    assert "code_shift" not in _meva(body).state_dict()
    with pytest.raises(ValueError, match="without code_affine"):
        init_code_affine(_meva(body), parts)


def test_coarse_term_is_the_paper_loss_on_the_coarse_regressors_output(body) -> None:
    """w_coarse adds w · VideoLoss(coarse pose, shape, camera); it exists only for a MEVA whose
    code comes from the VAE encoder of its coarse poses."""
    from meva.models.projection import parameter_outputs

    model = _meva(body, motion_code="vae_encoder").train()
    batch = _latent_batch(model)
    protocol = Protocol(window=W, overlap=0, seam="none")
    base, total, terms = _with_and_without(model, batch, w_coarse=0.5)
    torch.manual_seed(1)
    pred = model(batch["features"], with_smpl24=False)
    outputs = parameter_outputs(body, pred["coarse_pose_6d"], pred["coarse_shape"],
                                pred["coarse_cam"], with_smpl24=False)  # fmt: skip
    expected, _ = VideoLoss()(outputs, batch)
    assert terms["coarse"].item() == pytest.approx(expected.item(), rel=1e-5)
    assert (total - base).item() == pytest.approx(0.5 * expected.item(), rel=1e-4)
    assert expected.item() > 0
    with pytest.raises(ValueError, match="has no coarse regressor"):
        VideoLitModule(_meva(body), VideoLoss(), protocol, w_coarse=1.0)
    with pytest.raises(ValueError, match="w_coarse: expected a weight"):
        VideoLitModule(model, VideoLoss(), protocol, w_coarse=-1.0)
    tuned = _meva(body, motion_code="vae_encoder_tuned")
    with pytest.raises(ValueError, match="would come from the VAE encoder this model trains"):
        VideoLitModule(tuned, VideoLoss(), protocol, w_latent=1.0)
    VideoLitModule(tuned, VideoLoss(), protocol, w_coarse=1.0)


def test_validation_items_of_read_only_arrays_are_owned_copies_without_a_warning(body) -> None:
    import warnings

    import numpy as np

    from meva.training.video_module import SequenceDataset
    from meva.video.dataset import VideoSequence, owned_tensor

    T = 5
    features = np.arange(T * 4, dtype=np.float32).reshape(T, 4)
    features.flags.writeable = False  # as a memory-mapped cache hands it out
    seq = VideoSequence(name="s", dataset="d", fps=30.0, features=features,
                        kp2d=np.zeros((T, 14, 3), np.float32), w_smpl=np.zeros(T, np.float32),
                        w_3d=np.ones(T, np.float32), valid=np.ones(T, bool),
                        joints3d=np.ones((T, 14, 3), np.float32))  # fmt: skip
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # torch's "not writable" UserWarning would raise here
        item = SequenceDataset([seq])[0]
    assert torch.equal(item["features"], torch.from_numpy(features.copy()))
    item["features"][0, 0] = -1.0  # writing to it leaves the read-only source alone
    assert features[0, 0] == 0.0
    assert item["valid"].dtype == torch.bool and item["joints3d"].shape == (T, 14, 3)
    # A writable array is shared, not copied.
    writable = np.zeros((2, 3), np.float32)
    owned_tensor(writable, np.float32)[0, 0] = 5.0
    assert writable[0, 0] == 5.0
    # The evaluation's per-sequence prediction reads the same read-only features silently.
    from meva.training.eval_stage import _predict_one

    seq12 = VideoSequence(name="s", dataset="d", fps=30.0,
                          features=np.random.default_rng(0).random((12, D), np.float32),
                          kp2d=np.zeros((12, 14, 3), np.float32), w_smpl=np.zeros(12, np.float32),
                          w_3d=np.zeros(12, np.float32), valid=np.ones(12, bool),
                          pose=np.zeros((12, 72), np.float32),
                          betas=np.zeros((12, 10), np.float32))  # fmt: skip
    for array in (seq12.features, seq12.pose, seq12.betas):
        array.flags.writeable = False
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        out, _, verts = _predict_one(_meva(body), seq12, Protocol(window=W, overlap=0, seam="none"),
                                     None, True, 4, False, "fp32")  # fmt: skip
    assert out["joints3d"].shape == (12, 14, 3) and verts.shape[0] == 12


@contextlib.contextmanager
def _pose_aa_seen(model):
    """Records, for each forward of ``model`` inside the block, whether it output ``pose_aa``."""
    seen: list[bool] = []
    original = model.forward

    def recording(*args, **kwargs):
        out = original(*args, **kwargs)
        seen.append("pose_aa" in out)
        return out

    model.forward = recording
    try:
        yield seen
    finally:
        del model.forward


def test_training_skips_the_axis_angle_pose_only_a_discriminator_reads(body) -> None:
    """Without a motion discriminator the generator's forward computes no ``pose_aa`` (the
    losses read rotmat), and its loss and gradients are exactly those of the full forward."""
    model = _meva(body).train()
    batch = _latent_batch(model)
    module = VideoLitModule(model, VideoLoss(), Protocol(window=W, overlap=0, seam="none"))
    assert module.discriminator is None
    with _pose_aa_seen(model) as calls:
        torch.manual_seed(1)
        total, _ = module._generator_loss(batch)
    assert calls == [False]
    grads = torch.autograd.grad(total, [p for p in model.parameters() if p.requires_grad])
    torch.manual_seed(1)
    full = model(batch["features"], with_smpl24=False)  # with pose_aa, as before
    assert "pose_aa" in full
    reference, _ = VideoLoss()(full, batch)
    assert torch.equal(total, reference)
    ref_grads = torch.autograd.grad(reference, [p for p in model.parameters() if p.requires_grad])
    assert all(torch.equal(a, b) for a, b in zip(grads, ref_grads, strict=True))


def test_windowed_inference_computes_the_axis_angle_pose_only_when_asked(body) -> None:
    model = _meva(body)
    features = torch.randn(25, D, generator=torch.Generator().manual_seed(3))
    with _pose_aa_seen(model) as seen:
        plain = predict_sequence(model, features, W, 2, "cut", 4)
        with_aa = predict_sequence(model, features, W, 2, "cut", 4, extra=("pose_aa",))
    assert set(seen[: len(seen) // 2]) == {False} and set(seen[len(seen) // 2 :]) == {True}
    assert torch.equal(plain["pose_6d"], with_aa["pose_6d"]) and with_aa["pose_aa"].shape == (
        25,
        24,
        3,
    )


def test_validation_passes_mark_a_meva_as_validating(body) -> None:
    """The hooks around a validation pass set MEVA.validating (its projection may take
    validation_steps there) and clear it afterwards; a VIBE has no such flag to set."""
    model = _meva(body)
    module = VideoLitModule(model, VideoLoss(), Protocol(window=W, overlap=0, seam="none"))
    assert not model.validating
    module.on_validation_epoch_start()
    assert model.validating
    module.on_validation_epoch_end()  # no sequences: returns before logging
    assert not model.validating


def test_cosine_schedule_anneals_per_step_to_zero(body) -> None:
    """lr_schedule=cosine: a per-step CosineAnnealingLR over total_steps (lr → 0), for MEVA's
    automatic optimisation and VIBE's manual one; a plateau or an unknown name is refused
    without total_steps / by name."""
    model = _meva(body)
    protocol = Protocol(window=W, overlap=0, seam="none")
    module = VideoLitModule(model, VideoLoss(), protocol, lr=1e-3, lr_schedule="cosine",
                            total_steps=10)  # fmt: skip
    config = module.configure_optimizers()
    assert config["lr_scheduler"]["interval"] == "step"
    sched, opt = config["lr_scheduler"]["scheduler"], config["optimizer"]
    lrs = []
    for _ in range(10):
        opt.step()
        sched.step()
        lrs.append(opt.param_groups[0]["lr"])
    assert lrs[4] == pytest.approx(1e-3 * 0.5 * (1 + math.cos(math.pi * 5 / 10)))
    assert lrs[-1] == pytest.approx(0.0, abs=1e-12)
    assert all(a > b for a, b in itertools.pairwise(lrs))
    plateau = VideoLitModule(model, VideoLoss(), protocol).configure_optimizers()
    assert plateau["lr_scheduler"]["monitor"] == "val/pa_mpjpe"
    with pytest.raises(ValueError, match="needs total_steps"):
        VideoLitModule(model, VideoLoss(), protocol, lr_schedule="cosine")
    with pytest.raises(ValueError, match="lr_schedule: expected one of"):
        VideoLitModule(model, VideoLoss(), protocol, lr_schedule="linear", total_steps=5)
