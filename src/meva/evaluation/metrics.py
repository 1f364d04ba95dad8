"""Pose and motion error metrics of MEVA/VIBE evaluation (MEVA_REFERENCE §6.2).

Conventions:

- Inputs are numpy arrays or torch tensors of joints (T, J, 3) (vertices (T, V, 3)) in **metres**;
  they are converted to float64 numpy, so results do not depend on the input dtype.
- Scalar metrics return a float in **mm**; acceleration metrics in **mm/frame²** and velocity
  error in **mm/frame** (no fps factor, the community convention; the protocol converts to
  per-second units on request). ``*_per_frame`` variants return numpy arrays.
- ``pelvis`` selects the root that MPJPE and the acceleration/velocity metrics subtract from each
  input separately: ``"hips_midpoint"`` (the midpoint of joints 2 and 3, common-14 only, as MEVA),
  an int joint index (0 for SMPL-24 and H36M-17), or ``"none"``.
- PA-MPJPE, PCK and AUC align the **prediction onto the ground truth** per frame with the
  similarity transform (rotation, scale, translation) that minimises the squared joint error
  (Umeyama). The argument order is ``(pred, gt)`` everywhere; the transform is not symmetric.
- ``vis`` (T,) booleans: an acceleration term over frames (t, t+1, t+2), or a velocity term over
  (t, t+1), is kept only when all of its frames are visible. Per-frame variants mark dropped terms
  with NaN so the array stays aligned with time; scalar variants average the kept terms.
"""

from __future__ import annotations

import numpy as np
import torch

from meva.geometry.joints import COMMON14_PELVIS

__all__ = [
    "AUC_MAX_THRESHOLD_MM",
    "PCK_THRESHOLD_MM",
    "accel",
    "accel_error",
    "accel_error_per_frame",
    "accel_per_frame",
    "align_by_pelvis",
    "auc",
    "auc_from_errors",
    "auc_per_frame",
    "mpjpe",
    "mpjpe_per_frame",
    "pa_joint_errors",
    "pa_mpjpe",
    "pa_mpjpe_per_frame",
    "pck",
    "pck_from_errors",
    "pck_per_frame",
    "pve",
    "pve_per_frame",
    "similarity_align",
    "velocity_error",
    "velocity_error_per_frame",
]

PCK_THRESHOLD_MM = 150.0
# AUC integrates PCK over thresholds [0, AUC_MAX_THRESHOLD_MM] mm (MEVA: 0–199 mm).
AUC_MAX_THRESHOLD_MM = 199.0

_M_TO_MM = 1000.0

Pelvis = str | int
ArrayLike = np.ndarray | torch.Tensor


def _as_points(x: ArrayLike, name: str) -> np.ndarray:
    """Numpy array or torch tensor (T, J, 3) → float64 numpy, checking shape and values."""
    if isinstance(x, torch.Tensor):
        x = x.detach().cpu().double().numpy()
    elif isinstance(x, np.ndarray):
        x = x.astype(np.float64, copy=False)
    else:
        raise TypeError(f"{name}: expected a numpy array or torch tensor, got {type(x).__name__}")
    if x.ndim != 3 or x.shape[-1] != 3:
        raise ValueError(f"{name}: expected shape (T, J, 3) in metres, got {x.shape}")
    if x.shape[0] == 0 or x.shape[1] == 0:
        raise ValueError(f"{name}: expected at least one frame and one point, got {x.shape}")
    if not np.isfinite(x).all():
        raise ValueError(f"{name}: contains NaN or infinite values")
    return x


def _as_pair(pred: ArrayLike, gt: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
    p, g = _as_points(pred, "pred"), _as_points(gt, "gt")
    if p.shape != g.shape:
        raise ValueError(f"pred and gt: expected the same shape, got {p.shape} and {g.shape}")
    return p, g


def _as_vis(vis: ArrayLike | None, num_frames: int) -> np.ndarray | None:
    if vis is None:
        return None
    if isinstance(vis, torch.Tensor):
        vis = vis.detach().cpu().numpy()
    vis = np.asarray(vis)
    if vis.shape != (num_frames,):
        raise ValueError(f"vis: expected shape ({num_frames},), got {vis.shape}")
    if vis.dtype != np.bool_:
        if not np.isin(vis, (0, 1)).all():
            raise ValueError("vis: expected booleans (or 0/1 values)")
        vis = vis.astype(bool)
    return vis


def align_by_pelvis(joints: ArrayLike, pelvis: Pelvis = "hips_midpoint") -> np.ndarray:
    """Subtract the pelvis from every joint of every frame: (T, J, 3) → (T, J, 3), float64.

    ``pelvis``: ``"hips_midpoint"`` (mean of joints 2 and 3, the common-14 hips, so J must be 14),
    an int joint index, or ``"none"`` (returned unchanged).
    """
    x = _as_points(joints, "joints")
    if isinstance(pelvis, bool) or not isinstance(pelvis, str | int | np.integer):
        raise TypeError(f"pelvis: expected 'hips_midpoint', 'none' or an int, got {pelvis!r}")
    if pelvis == "none":
        return x
    if pelvis == "hips_midpoint":
        if x.shape[1] != 14:
            raise ValueError(
                f"pelvis='hips_midpoint' needs the common-14 joint set (J=14), got J={x.shape[1]};"
                " pass a joint index (0 for SMPL-24 or H36M-17) or 'none'"
            )
        root = x[:, list(COMMON14_PELVIS)].mean(axis=1, keepdims=True)
        return x - root
    if isinstance(pelvis, str):
        raise ValueError(f"pelvis: expected 'hips_midpoint', 'none' or an int, got {pelvis!r}")
    if not 0 <= pelvis < x.shape[1]:
        raise ValueError(f"pelvis: joint index {pelvis} out of range for J={x.shape[1]}")
    return x - x[:, int(pelvis) : int(pelvis) + 1]


def _mean(values: np.ndarray, what: str) -> float:
    kept = values[~np.isnan(values)]
    if kept.size == 0:
        raise ValueError(f"{what}: no term left to average (too few frames, or none visible)")
    return float(kept.mean())


def mpjpe_per_frame(pred: ArrayLike, gt: ArrayLike, pelvis: Pelvis = "hips_midpoint") -> np.ndarray:
    """Per-frame mean joint distance after pelvis alignment, (T,) mm."""
    p, g = _as_pair(pred, gt)
    p, g = align_by_pelvis(p, pelvis), align_by_pelvis(g, pelvis)
    return np.linalg.norm(p - g, axis=-1).mean(axis=-1) * _M_TO_MM


def mpjpe(pred: ArrayLike, gt: ArrayLike, pelvis: Pelvis = "hips_midpoint") -> float:
    """Mean per-joint position error after pelvis alignment, mm."""
    return float(mpjpe_per_frame(pred, gt, pelvis).mean())


def similarity_align(pred: ArrayLike, gt: ArrayLike) -> np.ndarray:
    """Per-frame similarity transform of ``pred`` onto ``gt``: returns s·R·pred + t, (T, J, 3).

    Umeyama's least-squares solution over the J points of each frame: centre both sets,
    K = Σ_j p̃_j g̃_jᵀ = U S Vᵀ, R = V diag(1, 1, sign det(V Uᵀ)) Uᵀ (a proper rotation),
    s = trace(R K) / Σ_j ‖p̃_j‖², t = ḡ − s R p̄. A frame whose prediction collapses to one point
    gets s = 0 (the limit), i.e. every joint at the ground-truth centroid.
    """
    p, g = _as_pair(pred, gt)
    p_mean, g_mean = p.mean(axis=1, keepdims=True), g.mean(axis=1, keepdims=True)
    p0, g0 = p - p_mean, g - g_mean
    K = np.einsum("tji,tjk->tik", p0, g0)  # (T, 3, 3)
    U, _, Vt = np.linalg.svd(K)
    V = np.swapaxes(Vt, -1, -2)
    Ut = np.swapaxes(U, -1, -2)
    d = np.sign(np.linalg.det(V @ Ut))  # ±1: V and U are orthogonal
    Z = np.broadcast_to(np.eye(3), K.shape).copy()
    Z[:, 2, 2] = d
    R = V @ Z @ Ut
    var = (p0**2).sum(axis=(1, 2))
    trace = np.einsum("tii->t", R @ K)
    s = np.where(var > 0, trace / np.where(var > 0, var, 1.0), 0.0)
    return s[:, None, None] * np.einsum("tik,tjk->tji", R, p0) + g_mean


def pa_joint_errors(pred: ArrayLike, gt: ArrayLike) -> np.ndarray:
    """Per-joint distances (T, J) in mm after aligning ``pred`` onto ``gt`` (similarity)."""
    p, g = _as_pair(pred, gt)
    return np.linalg.norm(similarity_align(p, g) - g, axis=-1) * _M_TO_MM


def pa_mpjpe_per_frame(pred: ArrayLike, gt: ArrayLike) -> np.ndarray:
    """Per-frame Procrustes-aligned MPJPE, (T,) mm (prediction aligned onto ground truth)."""
    return pa_joint_errors(pred, gt).mean(axis=-1)


def pa_mpjpe(pred: ArrayLike, gt: ArrayLike) -> float:
    """Procrustes-aligned MPJPE in mm: ``pred`` is aligned onto ``gt`` (order matters)."""
    return float(pa_mpjpe_per_frame(pred, gt).mean())


def pck_from_errors(errors_mm: np.ndarray, threshold_mm: float = PCK_THRESHOLD_MM) -> np.ndarray:
    """Percentage of joints with error ≤ ``threshold_mm``, over the last axis: (..., J) → (...)."""
    return (np.asarray(errors_mm) <= threshold_mm).mean(axis=-1) * 100.0


def auc_from_errors(
    errors_mm: np.ndarray, max_threshold_mm: float = AUC_MAX_THRESHOLD_MM
) -> np.ndarray:
    """Area under the PCK(τ) curve for τ ∈ [0, max], normalised to [0, 1]: (..., J) → (...).

    The exact integral, not a sum over integer thresholds: PCK(τ) is a step function, and
    (1/max)∫₀^max 1[e ≤ τ] dτ = clip(max − e, 0, max)/max for each joint error e, so the AUC is
    the mean of that over joints (what MEVA obtains numerically with scipy ``quad``).
    """
    e = np.asarray(errors_mm, dtype=np.float64)
    return (np.clip(max_threshold_mm - e, 0.0, max_threshold_mm) / max_threshold_mm).mean(axis=-1)


def pck_per_frame(
    pred: ArrayLike, gt: ArrayLike, threshold_mm: float = PCK_THRESHOLD_MM
) -> np.ndarray:
    """Per-frame PCK (T,) in % on Procrustes-aligned joint errors."""
    return pck_from_errors(pa_joint_errors(pred, gt), threshold_mm)


def pck(pred: ArrayLike, gt: ArrayLike, threshold_mm: float = PCK_THRESHOLD_MM) -> float:
    """PCK in % at ``threshold_mm`` (150 mm, as MEVA for MPI-INF-3DHP) after PA alignment."""
    return float(pck_per_frame(pred, gt, threshold_mm).mean())


def auc_per_frame(
    pred: ArrayLike, gt: ArrayLike, max_threshold_mm: float = AUC_MAX_THRESHOLD_MM
) -> np.ndarray:
    """Per-frame AUC (T,) in [0, 1] of PCK over 0–``max_threshold_mm`` after PA alignment."""
    return auc_from_errors(pa_joint_errors(pred, gt), max_threshold_mm)


def auc(pred: ArrayLike, gt: ArrayLike, max_threshold_mm: float = AUC_MAX_THRESHOLD_MM) -> float:
    """AUC in [0, 1] of PCK over thresholds 0–199 mm after PA alignment (exact integral)."""
    return float(auc_per_frame(pred, gt, max_threshold_mm).mean())


def pve_per_frame(pred_verts: ArrayLike, gt_verts: ArrayLike) -> np.ndarray:
    """Per-frame mean vertex distance (T,) in mm, without any alignment (as VIBE/MEVA)."""
    p = _as_points(pred_verts, "pred_verts")
    g = _as_points(gt_verts, "gt_verts")
    if p.shape != g.shape:
        raise ValueError(f"pred_verts and gt_verts: shapes differ, {p.shape} and {g.shape}")
    return np.linalg.norm(p - g, axis=-1).mean(axis=-1) * _M_TO_MM


def pve(pred_verts: ArrayLike, gt_verts: ArrayLike) -> float:
    """Per-vertex error in mm (mean over vertices and frames, no alignment)."""
    return float(pve_per_frame(pred_verts, gt_verts).mean())


def _terms_kept(vis: np.ndarray | None, num_terms: int, span: int) -> np.ndarray | None:
    """For term t over frames t..t+span-1: True when all of them are visible; None without vis."""
    if vis is None:
        return None
    kept = np.ones(num_terms, dtype=bool)
    for k in range(span):
        kept &= vis[k : k + num_terms]
    return kept


def _second_difference(x: np.ndarray) -> np.ndarray:
    """x_t − 2x_{t+1} + x_{t+2}, (T, J, 3) → (T−2, J, 3)."""
    return x[:-2] - 2.0 * x[1:-1] + x[2:]


def _check_min_frames(num_frames: int, need: int, what: str) -> None:
    if num_frames < need:
        raise ValueError(f"{what}: needs at least {need} frames, got {num_frames}")


def _aligned_pair(
    pred: ArrayLike, gt: ArrayLike, pelvis: Pelvis, need: int, what: str
) -> tuple[np.ndarray, np.ndarray]:
    """Prediction and ground truth, pelvis-aligned, with at least ``need`` frames."""
    p, g = _as_pair(pred, gt)
    p, g = align_by_pelvis(p, pelvis), align_by_pelvis(g, pelvis)
    _check_min_frames(p.shape[0], need, what)
    return p, g


def _term_norms(diff: np.ndarray, vis: np.ndarray | None, span: int) -> np.ndarray:
    """Per-term norms in mm of difference terms (N, J, 3), averaged over joints; a term over
    ``span`` frames is NaN unless all of them are visible."""
    values = np.linalg.norm(diff, axis=-1).mean(axis=-1) * _M_TO_MM
    kept = _terms_kept(vis, values.shape[0], span)
    return values if kept is None else np.where(kept, values, np.nan)


def accel_per_frame(
    pred: ArrayLike, vis: ArrayLike | None = None, pelvis: Pelvis = "hips_midpoint"
) -> np.ndarray:
    """Per-term acceleration magnitude (T−2,) in mm/frame²; term t spans frames t, t+1, t+2.

    ‖x_t − 2x_{t+1} + x_{t+2}‖ averaged over joints, after pelvis alignment. Terms touching an
    invisible frame are NaN.
    """
    x = align_by_pelvis(_as_points(pred, "pred"), pelvis)
    _check_min_frames(x.shape[0], 3, "accel")
    return _term_norms(_second_difference(x), _as_vis(vis, x.shape[0]), 3)


def accel(pred: ArrayLike, vis: ArrayLike | None = None, pelvis: Pelvis = "hips_midpoint") -> float:
    """Mean acceleration of the prediction in mm/frame² (a smoothness measure, no ground truth)."""
    return _mean(accel_per_frame(pred, vis, pelvis), "accel")


def accel_error_per_frame(
    pred: ArrayLike,
    gt: ArrayLike,
    vis: ArrayLike | None = None,
    pelvis: Pelvis = "hips_midpoint",
) -> np.ndarray:
    """Per-term acceleration error (T−2,) in mm/frame²; term t spans frames t, t+1, t+2.

    ‖Δ²pred_t − Δ²gt_t‖ averaged over joints, after pelvis alignment; terms whose three frames
    are not all visible are NaN (no wrap-around between the sequence's ends).
    """
    p, g = _aligned_pair(pred, gt, pelvis, 3, "accel_error")
    diff = _second_difference(p) - _second_difference(g)
    return _term_norms(diff, _as_vis(vis, p.shape[0]), 3)


def accel_error(
    pred: ArrayLike,
    gt: ArrayLike,
    vis: ArrayLike | None = None,
    pelvis: Pelvis = "hips_midpoint",
) -> float:
    """Mean acceleration error in mm/frame² over the kept terms (:func:`accel_error_per_frame`)."""
    return _mean(accel_error_per_frame(pred, gt, vis, pelvis), "accel_error")


def velocity_error_per_frame(
    pred: ArrayLike,
    gt: ArrayLike,
    vis: ArrayLike | None = None,
    pelvis: Pelvis = "hips_midpoint",
) -> np.ndarray:
    """Per-term velocity error (T−1,) in mm/frame; term t spans frames t, t+1 (NaN if dropped)."""
    p, g = _aligned_pair(pred, gt, pelvis, 2, "velocity_error")
    diff = np.diff(p, axis=0) - np.diff(g, axis=0)
    return _term_norms(diff, _as_vis(vis, p.shape[0]), 2)


def velocity_error(
    pred: ArrayLike,
    gt: ArrayLike,
    vis: ArrayLike | None = None,
    pelvis: Pelvis = "hips_midpoint",
) -> float:
    """Mean velocity error in mm/frame over the kept terms."""
    return _mean(velocity_error_per_frame(pred, gt, vis, pelvis), "velocity_error")
