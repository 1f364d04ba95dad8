"""Metrics on cases with known answers (MEVA_REFERENCE §6.2)."""

from __future__ import annotations

import numpy as np
import pytest
import roma
import torch
from scipy.integrate import quad
from scipy.spatial.transform import Rotation

from meva.evaluation import metrics


def _skeleton(rng: np.random.Generator, frames: int = 12, joints: int = 14) -> np.ndarray:
    """Random human-sized joints (T, J, 3) in metres."""
    return rng.normal(scale=0.3, size=(frames, joints, 3))


def _rotation(angle_deg: float, axis: tuple[float, float, float]) -> np.ndarray:
    axis = np.asarray(axis) / np.linalg.norm(axis)
    return Rotation.from_rotvec(np.deg2rad(angle_deg) * axis).as_matrix()


def test_pure_translation_gives_zero_mpjpe_after_pelvis_alignment() -> None:
    rng = np.random.default_rng(0)
    gt = _skeleton(rng)
    shift = rng.normal(size=(gt.shape[0], 1, 3))  # a different translation per frame
    pred = gt + shift
    assert metrics.mpjpe(pred, gt) == pytest.approx(0.0, abs=1e-9)
    # Without alignment the error is exactly the translation length.
    expected = np.linalg.norm(shift[:, 0], axis=-1).mean() * 1000
    assert metrics.mpjpe(pred, gt, pelvis="none") == pytest.approx(expected, rel=1e-12)


def test_hips_midpoint_is_the_pelvis_of_common14() -> None:
    rng = np.random.default_rng(1)
    joints = _skeleton(rng)
    aligned = metrics.align_by_pelvis(joints)
    np.testing.assert_allclose(aligned[:, 2] + aligned[:, 3], 0.0, atol=1e-12)
    np.testing.assert_allclose(aligned[:, 5] - aligned[:, 0], joints[:, 5] - joints[:, 0])


def test_joint_index_pelvis_for_smpl24() -> None:
    rng = np.random.default_rng(2)
    gt = _skeleton(rng, joints=24)
    pred = gt + rng.normal(size=(gt.shape[0], 1, 3))
    assert metrics.mpjpe(pred, gt, pelvis=0) == pytest.approx(0.0, abs=1e-9)
    with pytest.raises(ValueError, match="common-14"):
        metrics.mpjpe(pred, gt)  # hips_midpoint needs J = 14
    with pytest.raises(ValueError, match="out of range"):
        metrics.mpjpe(pred, gt, pelvis=24)


def test_similarity_of_gt_gives_zero_pa_mpjpe_but_not_zero_mpjpe() -> None:
    rng = np.random.default_rng(3)
    gt = _skeleton(rng)
    R = _rotation(30.0, (0.2, 1.0, 0.3))
    pred = 1.15 * gt @ R.T + np.array([0.4, -0.2, 3.0])
    assert metrics.pa_mpjpe(pred, gt) == pytest.approx(0.0, abs=1e-9)
    assert metrics.mpjpe(pred, gt) > 50.0


def test_similarity_align_matches_roma_umeyama() -> None:
    rng = np.random.default_rng(4)
    gt = _skeleton(rng)
    pred = gt @ _rotation(40, (1, 2, 3)).T * 0.9 + rng.normal(scale=0.05, size=gt.shape)
    R, t, s = roma.rigid_points_registration(
        torch.from_numpy(pred), torch.from_numpy(gt), compute_scaling=True
    )
    oracle = s[:, None, None] * torch.einsum("tik,tjk->tji", R, torch.from_numpy(pred)) + t[:, None]
    np.testing.assert_allclose(metrics.similarity_align(pred, gt), oracle.numpy(), atol=1e-10)


def test_pa_mpjpe_hand_checked_case_pins_the_argument_order() -> None:
    # Cross of 4 points. Aligning pred onto gt: R = I, s = (2+2+1+1)/4 = 1.5, every joint is
    # 0.5 m off → 500 mm. Aligning gt onto pred instead: s = 6/10 = 0.6, errors 0.2, 0.2, 0.4,
    # 0.4 m → 300 mm. The metric must give 500.
    pred = np.array([[[1.0, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0]]])
    gt = np.array([[[2.0, 0, 0], [-2, 0, 0], [0, 1, 0], [0, -1, 0]]])
    assert metrics.pa_mpjpe(pred, gt) == pytest.approx(500.0, rel=1e-12)
    assert metrics.pa_mpjpe(gt, pred) == pytest.approx(300.0, rel=1e-12)


def test_pa_mpjpe_is_not_symmetric_under_scale_and_the_order_is_pred_onto_gt() -> None:
    # pred = 1.08·R(12°)·(gt + noise): aligned onto gt the error is about the noise (gt units);
    # the swapped order measures it in the prediction's 8 % larger units (MEVA_REFERENCE §6.2).
    rng = np.random.default_rng(5)
    gt = _skeleton(rng, frames=40)
    noise = rng.normal(scale=0.02, size=gt.shape)
    pred = 1.08 * (gt + noise) @ _rotation(12.0, (0.3, 1.0, -0.2)).T + 0.5
    right, swapped = metrics.pa_mpjpe(pred, gt), metrics.pa_mpjpe(gt, pred)
    assert swapped / right == pytest.approx(1.08, abs=0.01)
    # The correct order stays just below the noise in gt units (the fitted 7 degrees of freedom
    # absorb a little of it); the swapped one lands above it.
    noise_level = np.linalg.norm(noise - noise.mean(axis=1, keepdims=True), axis=-1).mean() * 1000
    assert 0.9 * noise_level < right < noise_level < swapped


def test_constant_velocity_gives_zero_accel_and_quadratic_gives_known_accel() -> None:
    rng = np.random.default_rng(6)
    base = _skeleton(rng, frames=1)
    t = np.arange(20.0)[:, None, None]
    velocity = rng.normal(scale=0.01, size=(1, 14, 3))  # per-joint: survives pelvis alignment
    moving = base + velocity * t
    assert metrics.accel(moving) == pytest.approx(0.0, abs=1e-9)
    assert metrics.accel_error(moving, base + 0 * t) == pytest.approx(0.0, abs=1e-9)
    a = np.array([0.003, -0.004, 0.0])  # 5 mm/frame² on every joint
    quadratic = base + 0.5 * a * t**2
    assert metrics.accel(quadratic, pelvis="none") == pytest.approx(5.0, rel=1e-9)
    assert metrics.accel_per_frame(quadratic, pelvis="none").shape == (18,)


def test_accel_error_vis_drops_terms_with_an_invisible_frame_without_wrapping() -> None:
    T = 10
    gt = np.zeros((T, 14, 3))
    pred = gt.copy()
    pred[1, :, 0] = 0.002  # a 2 mm spike at frame 1: terms 0 (coefficient −2) and 1 (+1)
    per_term = metrics.accel_error_per_frame(pred, gt, pelvis="none")
    np.testing.assert_allclose(per_term, [4.0, 2.0] + [0.0] * (T - 4), atol=1e-12)
    vis = np.ones(T, dtype=bool)
    vis[-1] = False  # drops only term T−3; a wrap-around would also hit term 0
    assert metrics.accel_error(pred, gt, vis=vis, pelvis="none") == pytest.approx(6.0 / (T - 3))
    vis = np.ones(T, dtype=bool)
    vis[0] = False  # drops term 0 only
    assert metrics.accel_error(pred, gt, vis=vis, pelvis="none") == pytest.approx(2.0 / (T - 3))
    masked = metrics.accel_error_per_frame(pred, gt, vis=vis, pelvis="none")
    assert np.isnan(masked[0]) and not np.isnan(masked[1:]).any()
    vis[:] = True
    vis[1] = False  # frame 1 touches terms 0 and 1: nothing of the spike is left
    assert metrics.accel_error(pred, gt, vis=vis, pelvis="none") == pytest.approx(0.0)


def test_velocity_error_of_a_linear_drift() -> None:
    rng = np.random.default_rng(7)
    gt = _skeleton(rng)
    drift = np.array([0.003, 0.0, 0.004])  # 5 mm per frame
    pred = gt + drift * np.arange(gt.shape[0])[:, None, None]
    assert metrics.velocity_error(pred, gt, pelvis="none") == pytest.approx(5.0, rel=1e-9)
    assert metrics.velocity_error(pred, gt) == pytest.approx(0.0, abs=1e-9)  # a drift of the root


def test_pve_is_the_unaligned_vertex_distance() -> None:
    rng = np.random.default_rng(8)
    verts = rng.normal(size=(3, 50, 3))
    assert metrics.pve(verts + np.array([0.0, 0.006, 0.008]), verts) == pytest.approx(10.0)


def test_pck_and_auc_from_known_errors() -> None:
    errors = np.array([[100.0, 149.0, 150.0, 151.0, 300.0]])
    assert metrics.pck_from_errors(errors)[0] == pytest.approx(60.0)  # ≤ 150 mm counts
    expected = np.mean([quad(lambda tau, e=e: float(e <= tau), 0, 199, points=[min(e, 199)])[0]
                        for e in errors[0]]) / 199  # fmt: skip
    assert metrics.auc_from_errors(errors)[0] == pytest.approx(expected, abs=1e-6)
    assert metrics.auc_from_errors(np.array([99.5]))[()] == pytest.approx(0.5)


def test_pck_and_auc_on_pa_aligned_joints() -> None:
    # The cross of the PA test scaled to 0.2 m: every aligned joint is 100 mm off.
    pred = 0.2 * np.array([[[1.0, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0]]])
    gt = 0.2 * np.array([[[2.0, 0, 0], [-2, 0, 0], [0, 1, 0], [0, -1, 0]]])
    assert metrics.pck(pred, gt) == pytest.approx(100.0)
    assert metrics.pck(pred, gt, threshold_mm=99.0) == pytest.approx(0.0)
    assert metrics.auc(pred, gt) == pytest.approx(99.0 / 199.0)


def test_torch_and_numpy_inputs_agree() -> None:
    rng = np.random.default_rng(9)
    gt, pred = _skeleton(rng), _skeleton(rng)
    for fn in (metrics.mpjpe, metrics.pa_mpjpe, metrics.accel_error, metrics.velocity_error):
        assert fn(torch.from_numpy(pred).float(), torch.from_numpy(gt)) == pytest.approx(
            fn(pred, gt), rel=1e-5
        )
    assert isinstance(metrics.mpjpe_per_frame(torch.from_numpy(pred), gt), np.ndarray)


def test_bad_inputs_are_rejected_with_clear_errors() -> None:
    good = np.zeros((5, 14, 3))
    with pytest.raises(ValueError, match=r"pred: expected shape \(T, J, 3\)"):
        metrics.mpjpe(np.zeros((5, 14)), good)
    with pytest.raises(ValueError, match="same shape"):
        metrics.mpjpe(np.zeros((4, 14, 3)), good)
    with pytest.raises(TypeError, match="numpy array or torch tensor"):
        metrics.mpjpe([[0.0]], good)
    with pytest.raises(ValueError, match="NaN"):
        metrics.mpjpe(np.full((5, 14, 3), np.nan), good)
    with pytest.raises(ValueError, match=r"vis: expected shape \(5,\)"):
        metrics.accel_error(good, good, vis=np.ones(4, dtype=bool))
    with pytest.raises(ValueError, match="at least 3 frames"):
        metrics.accel(good[:2])
    with pytest.raises(ValueError, match="no term left"):
        metrics.accel_error(good, good, vis=np.zeros(5, dtype=bool))
