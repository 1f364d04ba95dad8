"""VIBE at tiny sizes: no VAE, causal encoder, regression from the mean pose, the optional motion
discriminator; the paper-size encoder."""

from __future__ import annotations

import pytest
import torch

from meva.geometry.body import BodyModel
from meva.geometry.rotations import aa_to_rotmat, rotmat_to_rot6d
from meva.models.vae import MotionVAE
from meva.models.vibe import VIBE, MotionDiscriminator, build_vibe

D = 12
ENCODER = {"hidden_size": 8, "num_layers": 2, "bidirectional": False, "activation": "relu",
           "linear": True, "residual": True}  # fmt: skip
MRR = {"hidden_dim": 16, "n_iter": 3, "dropout": 0.5, "activation": "none", "head_gain": 0.01}
DISC = {"enabled": True, "hidden_size": 8, "num_layers": 2, "attention_size": 8,
        "attention_layers": 3, "attention_dropout": 0.2}  # fmt: skip


@pytest.fixture(scope="module")
def body() -> BodyModel:
    return BodyModel.builtin()


def _vibe(body: BodyModel, **changes) -> VIBE:
    torch.manual_seed(0)
    return build_vibe(D, body, 16, **{"encoder": ENCODER, "regressor": MRR, **changes})


def test_vibe_has_no_vae_and_no_discriminator_by_default(body) -> None:
    model = _vibe(body)
    assert not any(isinstance(m, MotionVAE) for m in model.modules())
    assert not any("vae" in name or "motion_encoder" in name for name, _ in model.named_modules())
    assert model.discriminator is None
    assert _vibe(body, discriminator={**DISC, "enabled": False}).discriminator is None


def test_vibe_is_causal_frame_t_never_sees_later_frames(body) -> None:
    model = _vibe(body).eval()
    x = torch.randn(2, 16, D)
    later = x.clone()
    later[:, 9:] += torch.randn(2, 7, D)
    a, b = model(x), model(later)
    assert torch.equal(a["pose_6d"][:, :9], b["pose_6d"][:, :9])
    assert not torch.allclose(a["pose_6d"][:, 9:], b["pose_6d"][:, 9:])


def test_vibe_regresses_from_the_mean_pose_shape_and_camera(body) -> None:
    model = _vibe(body)
    aa = 0.3 * torch.randn(24, 3, generator=torch.Generator().manual_seed(2))
    pose = rotmat_to_rot6d(aa_to_rotmat(aa)).reshape(144)
    shape, cam = torch.linspace(0, 1, 10), torch.tensor([0.7, 0.1, 0.0])
    model.set_mean_parameters(shape, cam, pose)
    model.regressor.n_iter = 0
    out = model(torch.randn(1, 5, D))
    assert torch.equal(out["pose_6d"], pose.expand(1, 5, 144))
    torch.testing.assert_close(out["rotmat"][0, 0], aa_to_rotmat(aa), atol=1e-6, rtol=0)
    assert torch.equal(out["cam"], cam.expand(1, 5, 3))
    with pytest.raises(ValueError, match="pose_6d must be finite with shape"):
        model.set_mean_parameters(shape, cam, pose[:10])


def test_vibe_outputs_and_feature_check(body) -> None:
    out = _vibe(body).eval()(torch.randn(2, 7, D))  # any window length works
    assert out["joints3d"].shape == (2, 7, 14, 3) and out["kp2d"].shape == (2, 7, 14, 2)
    assert "vme_pose_6d" not in out
    with pytest.raises(ValueError, match="built for 12-d features, got 5-d"):
        _vibe(body)(torch.randn(1, 4, 5))


def test_motion_discriminator_scores_sequences_and_trains(body) -> None:
    model = _vibe(body, discriminator=DISC)
    disc = model.discriminator
    assert isinstance(disc, MotionDiscriminator)
    motion = torch.randn(3, 16, 69, requires_grad=True)
    scores = disc(motion)
    assert scores.shape == (3, 1)
    scores.sum().backward()
    assert motion.grad.abs().sum() > 0 and all(p.grad is not None for p in disc.parameters())
    # Attention pooling is a convex combination over time: the weights sum to 1 per sequence.
    disc.eval()
    hidden, _ = disc.gru(motion.detach().transpose(0, 1))
    weights = torch.softmax(disc.attention(hidden), dim=0)
    torch.testing.assert_close(weights.sum(dim=0), torch.ones(3, 1))
    with pytest.raises(ValueError, match="body-pose axis-angle"):
        disc(torch.randn(3, 16, 72))


def test_paper_size_encoder() -> None:
    enc = {**ENCODER, "hidden_size": 1024}
    model = build_vibe(2048, BodyModel.builtin(), 16, enc, {**MRR, "hidden_dim": 1024})
    params = sum(p.numel() for p in model.encoder.parameters())
    # GRU(2048 → 1024, 2 layers, one direction) + Linear(1024, 2048).
    gru = 3 * 1024 * (2048 + 1024 + 2) + 3 * 1024 * (1024 + 1024 + 2)
    assert params == gru + 1024 * 2048 + 2048
    assert sum(p.numel() for p in model.regressor.parameters()) == 3_469_469
