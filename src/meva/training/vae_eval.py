"""Reconstruction evaluation of the motion VAE on held-out motion (paper Tables 1 and 3).

Protocol:

- **Windows.** Each held-out clip is cut into non-overlapping whole windows of W frames from its
  start (:class:`meva.motion.windows.ValidationWindows`; the tail shorter than W is not used).
- **Camera-like frame.** Each window's root is re-oriented as 3DPW stores it: frame 0's root
  becomes a random orientation drawn as the RR augmentation does
  (:func:`meva.motion.augment.sample_root_rotation`, ``root_mode``, seeded per split and
  window), every frame keeps its root relative to frame 0; body joints and root translation are
  unchanged. This is what makes the RR augmentation matter (Table 3).
- **Reconstruction** with z = μ (eval mode); VAErec gets the window's own first frame.
- **Metrics** on common-14 joints from forward kinematics through the body model (the clip's
  betas, zeros when it has none), per window, then averaged over windows (all have W frames, so
  this is frame-weighted): MPJPE and PA-MPJPE (prediction aligned onto the ground truth) in mm,
  ACC-ERR and the mean acceleration ``accel`` in mm/frame² (pelvis-aligned, within a window).
  Two more split the error in a pose part and a motion part (pelvis-aligned joints, mm):
  ``pose_error``, the distance between the window's time-mean joints and the ground truth's,
  and ``motion_error``, the MPJPE of the joints about their own time means. The ground truth's
  ``motion`` (its joints' mean distance from their time mean) is what a static pose misses:
  the static oracle's ``motion_error`` equals it; a model that encodes motion comes below it.
- **References**, on the same windows:

  - *static oracle*: each window replaced by its own mean pose — for every joint (root
    included), the rotation closest in Frobenius norm to the mean of its W rotation matrices
    (the chordal L2 mean: SVD projection of the mean matrix onto SO(3)), held for all W frames;
    root translation unchanged. A model that beats it encodes motion, not just a pose.
  - *PCA*: a linear auto-encoder with the VAE's code size, fitted on training windows (the
    flattened W × 144 6D window, mean-centred, top ``latent_dim`` principal directions);
    reconstructions are decoded by Gram–Schmidt like the VAE's.
"""

from __future__ import annotations

import logging
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import roma
import torch

from meva.evaluation.metrics import accel, accel_error, align_by_pelvis, mpjpe, pa_mpjpe
from meva.geometry.body import BodyModel
from meva.geometry.rotations import rot6d_to_rotmat, rotmat_to_rot6d
from meva.models.vae import MotionVAE
from meva.motion.augment import RootMode, sample_root_rotation
from meva.motion.clip import MotionClip
from meva.motion.windows import ValidationWindows
from meva.precision import inference_precision

log = logging.getLogger(__name__)

__all__ = [
    "HeldOutWindows",
    "PCAReference",
    "evaluate_reconstruction",
    "held_out_windows",
    "pose_and_motion_error",
    "reconstruct",
    "static_oracle",
    "window_metrics",
]

NUM_JOINTS = 24
METHODS = ("vae", "static_oracle", "pca")


@dataclass(frozen=True)
class HeldOutWindows:
    """Evaluation windows of one split: ``rot6d`` (N, W, 144) in the camera-like frame,
    ``trans`` (N, W, 3) metres, ``betas`` (N, 10)."""

    split: str
    rot6d: torch.Tensor
    trans: torch.Tensor
    betas: torch.Tensor

    @property
    def num_windows(self) -> int:
        return int(self.rot6d.shape[0])

    @property
    def window(self) -> int:
        return int(self.rot6d.shape[1])


def reorient_root(rot6d: torch.Tensor, targets: torch.Tensor) -> torch.Tensor:
    """Windows (N, W, 144) with frame 0's root set to ``targets`` (N, 3, 3): R_t' = R·R_0⁻¹·R_t."""
    root = rot6d_to_rotmat(rot6d[..., :6])  # (N, W, 3, 3)
    change = targets.to(root.dtype).unsqueeze(1) @ root[:, :1].transpose(-1, -2)  # (N, 1, 3, 3)
    out = rot6d.clone()
    out[..., :6] = rotmat_to_rot6d(change @ root)
    return out


def held_out_windows(
    clips: Sequence[MotionClip],
    window: int,
    split: str,
    seed: int = 0,
    root_mode: RootMode | None = "hemisphere",
    max_windows: int | None = None,
) -> HeldOutWindows:
    """Non-overlapping W-frame windows of ``clips`` with a random root each (``root_mode=None``
    keeps the stored root). ``max_windows`` keeps an evenly spaced subset."""
    if not clips:
        raise ValueError(f"held-out split {split!r}: the corpus has no clip in this split")
    try:
        ds = ValidationWindows(clips, window)
    except ValueError as err:
        longest = max(c.num_frames for c in clips)
        raise ValueError(
            f"held-out split {split!r}: no clip is as long as the window W = {window} frames "
            f"(the longest has {longest}); shorten vae.model.window or use longer clips"
        ) from err
    index = np.arange(len(ds))
    if max_windows is not None and len(ds) > max_windows:
        index = np.unique(np.linspace(0, len(ds) - 1, max_windows).round().astype(int))
    items = [ds[int(i)] for i in index]
    rot6d = torch.stack([it["rot6d"] for it in items]).double()
    trans = torch.stack([it["trans"] for it in items]).double()
    betas = torch.stack([
        torch.as_tensor(clips[it["clip"]].betas if clips[it["clip"]].betas is not None
                        else np.zeros(10), dtype=torch.float64)
        for it in items
    ])  # fmt: skip
    if root_mode is not None:
        rng = np.random.default_rng([seed, sum(map(ord, split))])
        targets = torch.as_tensor(
            np.stack([sample_root_rotation(rng, root_mode) for _ in items]), dtype=torch.float64
        )
        rot6d = reorient_root(rot6d, targets)
    return HeldOutWindows(split=split, rot6d=rot6d, trans=trans, betas=betas)


def static_oracle(rot6d: torch.Tensor) -> torch.Tensor:
    """Windows (N, W, 144) replaced by their per-joint chordal-mean rotation, held for W frames."""
    N, W, _ = rot6d.shape
    rotmats = rot6d_to_rotmat(rot6d.reshape(N, W, NUM_JOINTS, 6))
    mean = roma.special_procrustes(rotmats.mean(dim=1))  # (N, 24, 3, 3), nearest rotation
    return rotmat_to_rot6d(mean).reshape(N, 1, -1).expand(N, W, -1).clone()


class PCAReference:
    """A linear auto-encoder of flattened windows: x̂ = m + (x − m) V Vᵀ with ``dim`` components."""

    def __init__(self, train_windows: torch.Tensor, dim: int, seed: int = 0) -> None:
        if train_windows.dim() != 3:
            raise ValueError(
                f"train_windows: expected (M, W, 144), got {tuple(train_windows.shape)}"
            )
        M = train_windows.shape[0]
        flat = train_windows.reshape(M, -1).double()
        if dim < 1 or dim > min(flat.shape):
            raise ValueError(
                f"PCA: code size {dim} must be in [1, min(windows, features)] = "
                f"[1, {min(flat.shape)}]; fit on more training windows (vae.eval.pca_windows)"
            )
        self.window = int(train_windows.shape[1])
        self.mean = flat.mean(0)
        centred = flat - self.mean
        if dim + 10 < min(flat.shape) // 2:
            gen_state = torch.random.get_rng_state()
            torch.manual_seed(seed)
            _, _, V = torch.svd_lowrank(centred, q=dim + 10, niter=6)
            torch.random.set_rng_state(gen_state)
        else:
            V = torch.linalg.svd(centred, full_matrices=False).Vh.T
        self.components = V[:, :dim].contiguous()  # (D, dim), orthonormal columns
        total = centred.pow(2).sum()
        self.explained = float((centred @ self.components).pow(2).sum() / total)

    def reconstruct(self, rot6d: torch.Tensor) -> torch.Tensor:
        """Windows (N, W, 144) → their projections on the PCA subspace (raw 6D, not unit)."""
        if rot6d.shape[1] != self.window:
            raise ValueError(f"PCA: fitted on {self.window}-frame windows, got {rot6d.shape[1]}")
        flat = rot6d.reshape(rot6d.shape[0], -1).double() - self.mean
        out = self.mean + (flat @ self.components) @ self.components.T
        return out.reshape(rot6d.shape)


@torch.no_grad()
def reconstruct(
    model: MotionVAE, rot6d: torch.Tensor, batch_size: int = 256, precision: str = "fp32"
) -> torch.Tensor:
    """VAE reconstructions (N, W, 144) with z = μ; VAErec gets each window's first frame.
    ``precision`` (resolved, :mod:`meva.precision`) is the network's; the output is fp64."""
    was_training = model.training
    model.eval()
    dtype = next(model.parameters()).dtype
    outs = []
    try:
        for start in range(0, rot6d.shape[0], batch_size):
            x = rot6d[start : start + batch_size].to(dtype)
            with inference_precision(precision, x.device.type):
                recon = model(x).recon
            outs.append(recon.double())
    finally:
        model.train(was_training)
    return torch.cat(outs)


def _joints(body: BodyModel, rot6d: torch.Tensor, windows: HeldOutWindows) -> torch.Tensor:
    N, W, _ = rot6d.shape
    dtype = body.v_template.dtype
    rotmats = rot6d_to_rotmat(rot6d.reshape(N, W, NUM_JOINTS, 6).double()).to(dtype)
    betas = windows.betas.to(dtype).unsqueeze(1)
    with torch.no_grad():
        return body.common14(rotmats, betas, windows.trans.to(dtype)).double()


def pose_and_motion_error(pred: torch.Tensor, gt: torch.Tensor) -> tuple[float, float]:
    """(pose_error, motion_error) in mm of one window (W, J, 3) in metres (module docstring)."""
    p, g = align_by_pelvis(pred), align_by_pelvis(gt)
    p_mean, g_mean = p.mean(axis=0), g.mean(axis=0)
    pose = np.linalg.norm(p_mean - g_mean, axis=-1).mean()
    motion = np.linalg.norm((p - p_mean) - (g - g_mean), axis=-1).mean()
    return float(pose * 1000.0), float(motion * 1000.0)


def _ground_truth_stats(gt_joints: torch.Tensor) -> dict[str, float]:
    """The ground truth's mean ``accel`` (mm/frame²) and ``motion``: its pelvis-aligned joints'
    mean distance (mm) from their time mean, i.e. the motion error of a held pose."""
    accels, motions = [], []
    for g in gt_joints:
        aligned = align_by_pelvis(g)
        accels.append(accel(g))
        motions.append(np.linalg.norm(aligned - aligned.mean(axis=0), axis=-1).mean() * 1000.0)
    return {"accel": float(np.mean(accels)), "motion": float(np.mean(motions))}


def window_metrics(
    pred_joints: torch.Tensor, gt_joints: torch.Tensor
) -> dict[str, float]:  # fmt: skip
    """Mean over windows of MPJPE, PA-MPJPE, pose and motion error (mm), ACC-ERR and accel
    (mm/frame²)."""
    per = {"mpjpe": [], "pa_mpjpe": [], "accel_error": [], "accel": [], "pose_error": [],
           "motion_error": []}  # fmt: skip
    for p, g in zip(pred_joints, gt_joints, strict=True):
        per["mpjpe"].append(mpjpe(p, g))
        per["pa_mpjpe"].append(pa_mpjpe(p, g))
        per["accel_error"].append(accel_error(p, g))
        per["accel"].append(accel(p))
        pose, motion = pose_and_motion_error(p, g)
        per["pose_error"].append(pose)
        per["motion_error"].append(motion)
    return {k: float(np.mean(v)) for k, v in per.items()}


def evaluate_reconstruction(
    model: MotionVAE,
    body: BodyModel,
    held_out: Sequence[HeldOutWindows],
    pca: PCAReference | None,
    precision: str = "fp32",
) -> dict[str, dict]:
    """Metrics of the VAE (run at ``precision``) and the references on every held-out split
    (see the module doc); the metrics themselves are computed in fp64."""
    results: dict[str, dict] = {}
    for windows in held_out:
        gt = _joints(body, windows.rot6d, windows)
        recons = {"vae": reconstruct(model, windows.rot6d, precision=precision),
                  "static_oracle": static_oracle(windows.rot6d)}  # fmt: skip
        if pca is not None:
            recons["pca"] = pca.reconstruct(windows.rot6d)
        split = {name: window_metrics(_joints(body, r, windows), gt) for name, r in recons.items()}
        split["ground_truth"] = _ground_truth_stats(gt)
        split["windows"] = windows.num_windows
        split["frames"] = windows.num_windows * windows.window
        results[windows.split] = split
    return results


def format_table(results: dict[str, dict]) -> str:
    """A Markdown table: one row per (split, method), MPJPE / PA-MPJPE / pose and motion error /
    ACC-ERR / accel, the ground truth's motion and accel in brackets."""
    lines = ["| split | method | MPJPE | PA-MPJPE | pose err | motion err (GT motion) | ACC-ERR "
             "| accel (GT) | windows |", "|---|---|---|---|---|---|---|---|---|"]  # fmt: skip
    for split, res in results.items():
        gt = res["ground_truth"]
        for name in METHODS:
            if name not in res:
                continue
            m = res[name]
            lines.append(
                f"| {split} | {name} | {m['mpjpe']:.1f} | {m['pa_mpjpe']:.1f} | "
                f"{m['pose_error']:.1f} | {m['motion_error']:.1f} ({gt['motion']:.1f}) | "
                f"{m['accel_error']:.2f} | {m['accel']:.2f} ({gt['accel']:.2f}) | "
                f"{res['windows']} |"
            )
    return "\n".join(lines)
