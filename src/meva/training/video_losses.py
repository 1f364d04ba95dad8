"""The video model's training losses (VIBE/MEVA's ``VIBELoss``, MEVA_REFERENCE §4.1).

Every term is computed on a batch of windows (N, T) and returns a scalar:

- **2D** (weight ``w_2d`` = 300): ``conf · (kp2d_pred − kp2d_gt)²`` averaged over **all**
  N·T·J·2 elements (as the original, frames without 2D labels have confidence 0 and still count in
  the denominator). Applies to every sample, 2D and 3D datasets alike.
- **3D** (``w_3d`` = 300): common-14 joints, each side centred on the midpoint of its hips
  (joints 2 and 3), squared error averaged over the elements of the frames whose ``w_3d`` > 0.
- **pose** (``w_pose`` = 60): squared error between the predicted rotation matrices and those
  of the ground-truth axis-angle, averaged over 24 × 3 × 3 per frame whose ``w_smpl`` > 0. (The
  original converts its prediction to axis-angle and back first; that round trip is the
  identity on rotations, so the matrices are compared directly.)
- **shape** (``w_shape`` = 0.06): squared error on the 10 betas of the ``w_smpl`` frames.

Optional, not in the paper (``latent_match_loss``, weight ``model.loss.w_latent``, off unless
set; issue #20): MEVA's E_motion code z against the frozen VAE encoder's μ of the same
ground-truth window, mean squared difference over the latent dimensions, averaged over the
windows whose every frame has SMPL labels (``w_smpl`` > 0); 0 when a batch has none.

Optional, not in the paper (``window_motion_loss``, weight ``model.loss.w_vme_motion``, off
unless set; issue #20): MEVA's coarse VME joints about their own window mean against the ground
truth's joints about theirs (both pelvis-centred), squared error averaged over the elements of
the windows whose every frame has ``w_3d`` > 0: the training counterpart of the evaluation's
within-window motion error (``meva.evaluation.motion``).

A sample contributes only the terms its labels allow: the 3D, pose and shape terms average over
the frames with a positive weight (each frame's error scaled by its weight, so 0/1 weights give
exactly the original's boolean selection) and are 0 when a batch has none. Padding frames carry
zero weights and zero confidences.
"""

from __future__ import annotations

from collections.abc import Mapping

import torch

from meva.geometry.rotations import aa_to_rot6d, aa_to_rotmat

__all__ = ["LOSS_TERMS", "VideoLoss", "labelled_windows", "latent_match_loss",
           "window_motion_loss"]  # fmt: skip

LOSS_TERMS = ("kp2d", "kp3d", "pose", "shape")
_HIPS = (2, 3)


def _require(mapping: Mapping[str, torch.Tensor], key: str, where: str) -> torch.Tensor:
    if key not in mapping:
        raise KeyError(f"{where}: missing {key!r} (have {sorted(mapping)})")
    return mapping[key]


def _pelvis_centred(joints: torch.Tensor) -> torch.Tensor:
    """Common-14 joints (..., 14, 3) minus the midpoint of the hips (joints 2 and 3)."""
    return joints - joints[..., list(_HIPS), :].mean(dim=-2, keepdim=True)


def _weighted_frame_mean(errors: torch.Tensor, weights: torch.Tensor) -> torch.Tensor:
    """Mean of per-frame mean errors (rows,) over frames with weight > 0 (0 when none)."""
    selected = weights > 0
    count = selected.sum()
    if count == 0:
        return errors.sum() * 0.0  # keeps the graph (and the device) without a NaN
    return (errors * weights).sum() / count


class VideoLoss(torch.nn.Module):
    """The weighted sum of the 2D, 3D, pose and shape terms; see the module docstring.

    ``forward(pred, batch)`` reads ``pred["kp2d"]`` (N, T, 14, 2), ``pred["joints3d"]``
    (N, T, 14, 3), ``pred["rotmat"]`` (N, T, 24, 3, 3), ``pred["shape"]`` (N, T, 10) and
    ``batch["kp2d"]`` (N, T, 14, 3: x, y, confidence), ``batch["joints3d"]``, ``batch["pose"]``
    (N, T, 72) axis-angle, ``batch["betas"]``, ``batch["w_3d"]``, ``batch["w_smpl"]`` (N, T).
    Returns ``(total, terms)`` with the unweighted terms (detached) in ``terms``.
    """

    def __init__(
        self, w_2d: float = 300.0, w_3d: float = 300.0, w_pose: float = 60.0, w_shape: float = 0.06
    ) -> None:
        super().__init__()
        for name, value in (("w_2d", w_2d), ("w_3d", w_3d), ("w_pose", w_pose),
                            ("w_shape", w_shape)):  # fmt: skip
            if isinstance(value, bool) or not isinstance(value, int | float) or value < 0:
                raise ValueError(f"{name}: expected a non-negative loss weight, got {value!r}")
        self.weights = {"kp2d": float(w_2d), "kp3d": float(w_3d), "pose": float(w_pose),
                        "shape": float(w_shape)}  # fmt: skip

    def terms(
        self, pred: Mapping[str, torch.Tensor], batch: Mapping[str, torch.Tensor]
    ) -> dict[str, torch.Tensor]:
        """The four unweighted terms (scalars with gradients)."""
        kp_pred = _require(pred, "kp2d", "pred")
        kp_gt = _require(batch, "kp2d", "batch")
        if kp_gt.shape[:-1] != kp_pred.shape[:-1] or kp_gt.shape[-1] != 3:
            raise ValueError(
                f"batch['kp2d']: expected {(*kp_pred.shape[:-1], 3)} (x, y, confidence), got "
                f"{tuple(kp_gt.shape)}"
            )
        conf = kp_gt[..., 2:3]
        kp2d = (conf * (kp_pred - kp_gt[..., :2]).pow(2)).mean()

        j_pred = _pelvis_centred(_require(pred, "joints3d", "pred"))
        j_gt = _pelvis_centred(_require(batch, "joints3d", "batch").to(j_pred.dtype))
        frames = j_pred.shape[:-2]
        w_3d = _require(batch, "w_3d", "batch").to(j_pred.dtype).reshape(-1)
        per_frame_3d = (j_pred - j_gt).pow(2).reshape(frames.numel(), -1).mean(dim=1)
        kp3d = _weighted_frame_mean(per_frame_3d, w_3d)

        rot_pred = _require(pred, "rotmat", "pred")
        pose_gt = _require(batch, "pose", "batch").to(rot_pred.dtype)
        rot_gt = aa_to_rotmat(pose_gt.reshape(*pose_gt.shape[:-1], -1, 3))
        w_smpl = _require(batch, "w_smpl", "batch").to(rot_pred.dtype).reshape(-1)
        per_frame_pose = (rot_pred - rot_gt).pow(2).reshape(w_smpl.numel(), -1).mean(dim=1)
        pose = _weighted_frame_mean(per_frame_pose, w_smpl)

        shape_pred = _require(pred, "shape", "pred")
        betas = _require(batch, "betas", "batch").to(shape_pred.dtype)
        per_frame_shape = (shape_pred - betas).pow(2).reshape(w_smpl.numel(), -1).mean(dim=1)
        shape = _weighted_frame_mean(per_frame_shape, w_smpl)
        return {"kp2d": kp2d, "kp3d": kp3d, "pose": pose, "shape": shape}

    def forward(
        self, pred: Mapping[str, torch.Tensor], batch: Mapping[str, torch.Tensor]
    ) -> tuple[torch.Tensor, dict[str, torch.Tensor]]:
        """``(total, terms)``: total = Σ weight · term; terms detached for logging."""
        terms = self.terms(pred, batch)
        total = sum(self.weights[k] * v for k, v in terms.items())
        return total, {k: v.detach() for k, v in terms.items()}


def labelled_windows(batch: Mapping[str, torch.Tensor]) -> tuple[torch.Tensor, torch.Tensor]:
    """The windows of ``batch`` whose every frame has SMPL labels: their mask (N,) bool and their
    ground-truth pose as 6D (n, T, 144) (column layout, ``meva.geometry.rotations``)."""
    w_smpl = _require(batch, "w_smpl", "batch")
    pose = _require(batch, "pose", "batch")
    mask = (w_smpl > 0).all(dim=1)
    chosen = pose[mask]
    joints = chosen.shape[-1] // 3
    return mask, aa_to_rot6d(chosen.reshape(*chosen.shape[:2], joints, 3)).flatten(2)


def latent_match_loss(z: torch.Tensor, mu: torch.Tensor, mask: torch.Tensor) -> torch.Tensor:
    """Mean over the windows of ``mask`` (N,) of the mean squared difference between E_motion's
    codes ``z`` (N, L) and the VAE's μ (n, L) of those windows (n = mask.sum()); 0 when n = 0
    (keeping the graph)."""
    if mu.shape[0] != int(mask.sum()) or (mu.shape[0] and mu.shape[1:] != z.shape[1:]):
        raise ValueError(f"latent_match_loss: μ {tuple(mu.shape)} must have one row per masked "
                         f"window of z {tuple(z.shape)} ({int(mask.sum())})")  # fmt: skip
    if mu.shape[0] == 0:
        return z.sum() * 0.0
    return (z[mask] - mu.to(z.dtype)).pow(2).mean()


def window_motion_loss(
    pred_joints: torch.Tensor, gt_joints: torch.Tensor, w_3d: torch.Tensor
) -> torch.Tensor:
    """Squared error of the pelvis-centred joints (N, T, 14, 3) about their window mean against
    the ground truth's about theirs, averaged over the elements of the windows whose every frame
    has ``w_3d`` (N, T) > 0; 0 when none (keeping the graph)."""
    if pred_joints.shape != gt_joints.shape or pred_joints.shape[:2] != w_3d.shape:
        shapes = (tuple(pred_joints.shape), tuple(gt_joints.shape), tuple(w_3d.shape))
        raise ValueError(f"window_motion_loss: joints {shapes[0]} and {shapes[1]}, w_3d "
                         f"{shapes[2]} disagree")  # fmt: skip
    mask = (w_3d > 0).all(dim=1)
    if not mask.any():
        return pred_joints.sum() * 0.0
    p = _pelvis_centred(pred_joints[mask])
    g = _pelvis_centred(gt_joints[mask].to(p.dtype))
    return ((p - p.mean(dim=1, keepdim=True)) - (g - g.mean(dim=1, keepdim=True))).pow(2).mean()
