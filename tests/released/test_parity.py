"""The released MEVA, VIBE and VAE, loaded into the project's own networks, compute what the
original code computes (``../shared/data/official_parity``): every output before the body model
to 1e-5 relative in fp32, directly and through ``stage=predict released.checkpoint=...``."""

from __future__ import annotations

import logging
from pathlib import Path

import numpy as np
import pytest
import torch

from ci_config import ci_cfg
from meva import pipeline
from meva.geometry.body import BodyModel
from meva.precision import inference_precision
from meva.released.files import read_released
from meva.released.weights import build_released

RTOL = 1e-5
log = logging.getLogger(__name__)


def relative_error(ours, theirs) -> float:
    """max |ours − theirs| / max |theirs| (in float64)."""
    ours = np.asarray(torch.as_tensor(ours).double())
    theirs = np.asarray(theirs, dtype=np.float64)
    assert ours.shape == theirs.shape
    return float(np.abs(ours - theirs).max() / np.abs(theirs).max())


def gram_schmidt_gain(pose_6d: torch.Tensor) -> torch.Tensor:
    """Per rotation, how much 6D → rotation matrix amplifies an error of the 6D: 1 / |the
    second column's part orthogonal to the first| (both normalised), ≥ 1. Where the two columns
    are nearly parallel the last bits of the regressor's products decide the matrix."""
    a1, a2 = pose_6d[..., :3], pose_6d[..., 3:]
    b1 = a1 / a1.norm(dim=-1, keepdim=True)
    a2 = a2 / a2.norm(dim=-1, keepdim=True)
    return 1 / (a2 - (b1 * a2).sum(-1, keepdim=True) * b1).norm(dim=-1)


def check_rotmat(rotmat: torch.Tensor, pose_6d: torch.Tensor, theirs: np.ndarray) -> float:
    """Rotation matrices to RTOL per entry, the tolerance scaled by the rotation's
    :func:`gram_schmidt_gain` over its median (a well-conditioned rotation gets RTOL itself).
    Returns the plain maximum relative error."""
    err = (rotmat.double() - torch.from_numpy(theirs).double()).abs().amax((-1, -2))
    gain = gram_schmidt_gain(pose_6d.double().reshape(*rotmat.shape[:-2], 6))
    allowed = RTOL * torch.clamp(gain / gain.median(), min=1.0)
    assert (err <= allowed).all(), (err / allowed).max()
    return relative_error(rotmat, theirs)


def theta(out: dict[str, torch.Tensor]) -> torch.Tensor:
    """The original's theta: camera (3), axis-angle pose (72), shape (10)."""
    n, t = out["cam"].shape[:2]
    return torch.cat([out["cam"], out["pose_aa"].reshape(n, t, 72), out["shape"]], dim=-1)


def test_the_released_vae_encodes_and_decodes_as_the_original(files, official) -> None:
    released = read_released(files["vae"])
    assert released.kind == "VAErecV2"
    built = build_released(released, None)
    assert built.vae_cfg["latent_dim"] == 512 and built.vae_cfg["encoder_hidden"] == 512
    assert built.vae_cfg["mlp_hidden"] == [1024, 512] and built.vae_cfg["window"] == 90
    with torch.no_grad():
        mu, logvar = built.model.encode(torch.from_numpy(official["vae_x"]).transpose(0, 1))
        decoded = built.model.decode(mu).transpose(0, 1)
    errors = {"vae_mu": relative_error(mu, official["vae_mu"]),
              "vae_logvar": relative_error(logvar, official["vae_logvar"]),
              "vae_decoded_mu": relative_error(decoded, official["vae_decoded_mu"])}  # fmt: skip
    log.info("VAE parity (max relative error): %s", errors)
    assert max(errors.values()) <= RTOL, errors


def test_the_released_meva_computes_the_originals_outputs(files, official) -> None:
    released = read_released(files["meva"])
    assert released.kind == "MEVA"
    assert released.ignored == ("regressor.smpl.betas", "smpl.faces_tensor")
    built = build_released(released, BodyModel.builtin())
    cfg = built.model_cfg
    assert (cfg["encoder"]["hidden_size"], cfg["encoder"]["num_layers"]) == (1024, 2)
    assert cfg["encoder"]["bidirectional"] and cfg["motion_encoder"]["hidden_size"] == 512
    assert built.feature_dim == 2048 and built.model.seqlen == 90
    assert set(built.unused) == {"regressor.init_pose", "vae_init_mlp.0.weight",
                                 "vae_init_mlp.0.bias", "vae_init_mlp.2.weight",
                                 "vae_init_mlp.2.bias"}  # fmt: skip
    with torch.no_grad():
        out = built.model(torch.from_numpy(official["meva_features"]))
    errors = {"meva_motion_z": relative_error(out["motion_z"], official["meva_motion_z"]),
              "meva_vme_6d": relative_error(out["vme_pose_6d"], official["meva_vme_6d"]),
              "meva_theta": relative_error(theta(out), official["meva_theta"])}  # fmt: skip
    errors["meva_rotmat"] = check_rotmat(out["rotmat"], out["pose_6d"], official["meva_rotmat"])
    log.info("MEVA parity (max relative error): %s", errors)
    assert max(v for k, v in errors.items() if k != "meva_rotmat") <= RTOL, errors


def test_the_released_vibe_computes_the_originals_outputs(files, official) -> None:
    released = read_released(files["vibe"])
    assert released.kind == "VIBE"
    built = build_released(released, BodyModel.builtin())
    assert not built.model_cfg["encoder"]["bidirectional"] and built.model.seqlen == 16
    with torch.no_grad():
        out = built.model(torch.from_numpy(official["meva_features"][:, :16]))
    errors = {"vibe_theta": relative_error(theta(out), official["vibe_theta"])}
    errors["vibe_rotmat"] = check_rotmat(out["rotmat"], out["pose_6d"], official["vibe_rotmat"])
    log.info("VIBE parity (max relative error): %s", errors)
    assert errors["vibe_theta"] <= RTOL, errors
    # SPIN's initial pose was permuted into the project's 6D layout: R00, R01 → columns 0, 3.
    assert (
        relative_error(
            built.model.mean_pose.reshape(24, 6)[:, [0, 3]],
            official["regressor.init_pose"].reshape(24, 6)[:, [0, 1]],
        )
        == 0.0
    )


@pytest.mark.parametrize("kind", ["meva", "vibe"])
def test_predict_with_a_released_checkpoint_writes_the_originals_pose_betas_and_camera(
    kind: str, files, official, tmp_path: Path
) -> None:
    frames = 90 if kind == "meva" else 16
    cfg0 = ci_cfg(tmp_path, "predict")
    features = official["meva_features"][1, :frames]
    np.savez(tmp_path / "window.npz", features=features, fps=float(cfg0.video.fps))
    cfg = ci_cfg(tmp_path, "predict", f"model={kind}", f"released.checkpoint={files[kind]}",
                 f"predict.input={tmp_path}/window.npz", "predict.bvh=false",
                 "predict.preview=false")  # fmt: skip
    pipeline.run(cfg)
    (plan,) = [p for p in pipeline.plan_stages(pipeline.released_config(cfg))
               if p.stage == "predict"]  # fmt: skip
    assert set(plan.upstream) == {"released"}
    out = np.load(tmp_path / "runs" / "predict" / plan.key / "window.npz")
    want = official[f"{kind}_theta"][1]
    errors = {"pred_cam": relative_error(out["pred_cam"], want[:, :3]),
              "pose": relative_error(out["pose"], want[:, 3:75]),
              "betas": relative_error(out["betas"], want[:, 75:])}  # fmt: skip
    log.info("%s through stage=predict (max relative error): %s", kind, errors)
    assert max(errors.values()) <= RTOL, errors


def test_under_bf16_mixed_the_difference_is_measured_not_hidden(files, official) -> None:
    """bf16 products leave ~3e-3 relative on the code, the VME, camera and shape (reported in
    docs/models.md); the parity above holds in fp32 only."""
    built = build_released(read_released(files["meva"]), BodyModel.builtin())
    with torch.no_grad(), inference_precision("bf16-mixed", "cpu"):
        out = built.model(torch.from_numpy(official["meva_features"]))
    want = official["meva_theta"]
    errors = {"meva_motion_z": relative_error(out["motion_z"].float(), official["meva_motion_z"]),
              "meva_vme_6d": relative_error(out["vme_pose_6d"].float(), official["meva_vme_6d"]),
              "cam": relative_error(out["cam"].float(), want[..., :3]),
              "shape": relative_error(out["shape"].float(), want[..., 75:])}  # fmt: skip
    log.info("MEVA under bf16-mixed (max relative error): %s", errors)
    assert all(1e-4 < e < 2e-2 for e in errors.values()), errors
