"""Rotation post-filters: known answers, smoothing effect, form and type preservation."""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch
from scipy.spatial.transform import Rotation

from meva.evaluation.filters import FILTERS, make_filter
from meva.evaluation.metrics import accel_error
from meva.geometry.joints import SMPL_PARENTS

SMOOTHING = ("average", "causal_slerp", "one_euro")


def _about_z(angles: np.ndarray) -> np.ndarray:
    """Axis-angle (T, 1, 3) of rotations by ``angles`` (T,) about z."""
    return np.stack([np.zeros_like(angles), np.zeros_like(angles), angles], axis=-1)[:, None]


def _forward_kinematics(aa: np.ndarray, offsets: np.ndarray) -> np.ndarray:
    """Joints (T, 24, 3) of an SMPL-tree skeleton posed by local axis-angle (T, 24, 3)."""
    local = Rotation.from_rotvec(aa.reshape(-1, 3)).as_matrix().reshape(*aa.shape[:2], 3, 3)
    glob = np.empty_like(local)
    pos = np.zeros(aa.shape)
    glob[:, 0] = local[:, 0]
    for j in range(1, 24):
        p = SMPL_PARENTS[j]
        glob[:, j] = glob[:, p] @ local[:, j]
        pos[:, j] = pos[:, p] + np.einsum("tik,k->ti", glob[:, p], offsets[j])
    return pos


def _jittery_sequence(seed: int = 0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """60 frames of smooth SMPL-24 motion, the same with 3° rotation jitter, and bone offsets."""
    rng = np.random.default_rng(seed)
    t = np.arange(60)[:, None, None] / 30.0
    amplitude = rng.uniform(0.2, 0.6, size=(1, 24, 3))
    freq = rng.uniform(0.3, 1.2, size=(1, 24, 3))
    phase = rng.uniform(0, 2 * np.pi, size=(1, 24, 3))
    clean = amplitude * np.sin(2 * np.pi * freq * t + phase)
    jitter = Rotation.from_rotvec(rng.normal(scale=np.deg2rad(3.0), size=(60 * 24, 3)))
    noisy = (Rotation.from_rotvec(clean.reshape(-1, 3)) * jitter).as_rotvec().reshape(clean.shape)
    offsets = rng.normal(scale=0.15, size=(24, 3))
    return clean, noisy, offsets


@pytest.mark.parametrize("name", SMOOTHING)
def test_each_filter_lowers_accel_error_on_a_jittery_sequence(name: str) -> None:
    clean, noisy, offsets = _jittery_sequence()
    gt = _forward_kinematics(clean, offsets)
    before = accel_error(_forward_kinematics(noisy, offsets), gt, pelvis=0)
    filtered = make_filter(name)(noisy)
    after = accel_error(_forward_kinematics(filtered, offsets), gt, pelvis=0)
    assert after < 0.8 * before, (name, before, after)


@pytest.mark.parametrize("name", SMOOTHING)
def test_matrix_input_gives_the_same_rotations_as_axis_angle(name: str) -> None:
    _, noisy, _ = _jittery_sequence(1)
    mats = Rotation.from_rotvec(noisy.reshape(-1, 3)).as_matrix().reshape(60, 24, 3, 3)
    out_mats = make_filter(name)(mats)
    assert out_mats.shape == mats.shape
    out_aa = make_filter(name)(noisy)
    expected = Rotation.from_rotvec(out_aa.reshape(-1, 3)).as_matrix().reshape(mats.shape)
    np.testing.assert_allclose(out_mats, expected, atol=1e-9)


@pytest.mark.parametrize("dtype", [np.float64, np.float32])
def test_average_filter_leaves_a_constant_rotation_unchanged(dtype) -> None:
    rng = np.random.default_rng(2)
    aa = np.repeat(rng.uniform(-1.5, 1.5, size=(1, 24, 3)), 60, axis=0).astype(dtype)
    out = make_filter("average")(aa)
    assert out.dtype == dtype
    assert np.abs(out - aa).max() < 1e-6
    mats = Rotation.from_rotvec(aa.reshape(-1, 3)).as_matrix().reshape(60, 24, 3, 3)
    assert np.abs(make_filter("average")(mats) - mats).max() < 1e-6


def test_average_filter_known_answer_about_a_fixed_axis() -> None:
    angles = np.array([0.0, 0.4, 0.2, 1.0, 1.1])
    out = make_filter("average")(_about_z(angles))
    expected = np.append((angles[:-1] + angles[1:]) / 2, angles[-1])  # last frame unchanged
    np.testing.assert_allclose(out[:, 0, 2], expected, atol=1e-12)
    np.testing.assert_allclose(out[:, 0, :2], 0.0, atol=1e-12)


def test_causal_slerp_ratio_is_the_weight_of_the_current_frame() -> None:
    angles = np.array([0.0, 1.0, 1.0, 1.0])
    out = make_filter("causal_slerp", ratio=0.3)(_about_z(angles))[:, 0, 2]
    # q̃_t = slerp(q̃_{t−1}, q_t, 0.3): 0, 0.3, 0.3 + 0.3·0.7, … — not 0.7 at t = 1.
    np.testing.assert_allclose(out, [0.0, 0.3, 0.51, 0.657], atol=1e-12)
    np.testing.assert_allclose(make_filter("causal_slerp", ratio=1.0)(_about_z(angles)),
                               _about_z(angles), atol=1e-12)  # fmt: skip


def test_causal_slerp_handles_quaternion_sign_flips() -> None:
    # Rotations near π about z flip quaternion sign between frames; the filter must still move
    # along the short arc (from 3.1 towards −3.1 ≡ 3.183), not back through 0.
    angles = np.array([3.1, -3.1])
    out = make_filter("causal_slerp", ratio=0.5)(_about_z(angles))
    rot = Rotation.from_rotvec(out[1, 0])
    expected = Rotation.from_rotvec([0, 0, (3.1 + 2 * math.pi - 3.1) / 2])
    assert (rot.inv() * expected).magnitude() < 1e-9


def test_one_euro_with_zero_beta_is_an_exponential_smoother_of_the_components() -> None:
    angles = np.array([0.0, 0.5, 0.3, 0.9, 1.2, 1.0])
    fps, min_cutoff = 30.0, 2.0
    out = make_filter("one_euro", min_cutoff=min_cutoff, beta=0.0, fps=fps)(_about_z(angles))
    alpha = 1.0 / (1.0 + fps / (2 * math.pi * min_cutoff))
    c, s = np.cos(angles / 2), np.sin(angles / 2)
    for t in range(1, len(angles)):
        c[t] = c[t - 1] + alpha * (c[t] - c[t - 1])
        s[t] = s[t - 1] + alpha * (s[t] - s[t - 1])
    np.testing.assert_allclose(out[:, 0, 2], 2 * np.arctan2(s, c), atol=1e-12)


def test_one_euro_beta_reduces_lag_on_fast_motion() -> None:
    angles = np.linspace(0.0, 2.0, 30)  # 2 rad/s at 30 fps
    target = _about_z(angles)
    lag = {}
    for beta in (0.0, 2.0):
        out = make_filter("one_euro", min_cutoff=1.0, beta=beta)(target)
        lag[beta] = np.abs(out[:, 0, 2] - angles).mean()
    assert lag[2.0] < 0.5 * lag[0.0]


def test_type_dtype_and_device_are_preserved_and_none_is_the_identity() -> None:
    _, noisy, _ = _jittery_sequence(3)
    x = torch.from_numpy(noisy).float()
    for name in FILTERS:
        out = make_filter(name)(x)
        assert isinstance(out, torch.Tensor) and out.dtype == torch.float32
        assert out.shape == x.shape
    assert make_filter("none")(noisy) is noisy


def test_bad_filter_names_parameters_and_inputs() -> None:
    with pytest.raises(ValueError, match="post_filter: expected one of"):
        make_filter("slerp")
    with pytest.raises(TypeError, match="unknown parameter"):
        make_filter("average", ratio=0.5)
    with pytest.raises(ValueError, match="ratio"):
        make_filter("causal_slerp", ratio=0.0)
    with pytest.raises(ValueError, match="min_cutoff"):
        make_filter("one_euro", min_cutoff=-1.0)
    with pytest.raises(ValueError, match=r"\(T, J, 3\)"):
        make_filter("average")(np.zeros((10, 3)))
    with pytest.raises(ValueError, match="NaN"):
        make_filter("average")(np.full((4, 2, 3), np.nan))
