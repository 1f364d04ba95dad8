"""Left/right mirroring of axis-angle poses and point sets."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from scipy.spatial.transform import Rotation

from meva.geometry.joints import COMMON14_MIRROR, SMPL24_MIRROR
from meva.geometry.mirror import mirror_aa, mirror_points, mirror_translation

M = np.diag([-1.0, 1.0, 1.0])


def _poses(n: int = 20, seed: int = 0) -> np.ndarray:
    return np.random.default_rng(seed).normal(scale=0.8, size=(n, 24, 3))


def test_mirror_of_mirror_is_identity_numpy_and_torch() -> None:
    poses = _poses()
    assert np.array_equal(mirror_aa(mirror_aa(poses)), poses)
    t = torch.as_tensor(poses, dtype=torch.float32)
    assert torch.equal(mirror_aa(mirror_aa(t)), t)
    points = poses[:, :14]
    assert np.array_equal(mirror_points(mirror_points(points, COMMON14_MIRROR), COMMON14_MIRROR),
                          points)  # fmt: skip


def test_types_are_kept_and_inputs_untouched() -> None:
    poses = _poses(3)
    copy = poses.copy()
    out = mirror_aa(poses)
    assert isinstance(out, np.ndarray) and out.dtype == poses.dtype
    assert np.array_equal(poses, copy)
    t = torch.as_tensor(poses)
    assert isinstance(mirror_aa(t), torch.Tensor) and mirror_aa(t).dtype == torch.float64
    assert isinstance(mirror_points(t, SMPL24_MIRROR), torch.Tensor)
    assert isinstance(mirror_translation(t[:, 0]), torch.Tensor)


def test_mirror_aa_is_m_r_m_with_the_joints_swapped() -> None:
    poses = _poses(5, seed=1)
    R = Rotation.from_rotvec(poses.reshape(-1, 3)).as_matrix().reshape(5, 24, 3, 3)
    mirrored = Rotation.from_rotvec(mirror_aa(poses).reshape(-1, 3)).as_matrix().reshape(R.shape)
    for j, source in enumerate(SMPL24_MIRROR):
        assert np.allclose(mirrored[:, j], M @ R[:, source] @ M, atol=1e-12)


def test_mirror_aa_matches_meva_euler_recipe() -> None:
    """MEVA's flip: intrinsic 'ZXY' Euler angles, negate Z and Y, keep X, swap the joints."""
    poses = _poses(5, seed=2)
    euler = Rotation.from_rotvec(poses.reshape(-1, 3)).as_euler("ZXY")
    euler[:, [0, 2]] *= -1
    recipe = Rotation.from_euler("ZXY", euler).as_matrix().reshape(5, 24, 3, 3)[:, SMPL24_MIRROR]
    ours = Rotation.from_rotvec(mirror_aa(poses).reshape(-1, 3)).as_matrix().reshape(5, 24, 3, 3)
    assert np.allclose(ours, recipe, atol=1e-9)


def test_mirror_points_negates_x_and_permutes() -> None:
    points = np.random.default_rng(3).normal(size=(4, 24, 3))
    out = mirror_points(points, SMPL24_MIRROR)
    assert np.array_equal(out[:, 1], points[:, 2] * [-1, 1, 1])
    assert np.array_equal(out[:, 0], points[:, 0] * [-1, 1, 1])
    assert np.array_equal(mirror_translation(points[:, 0]), points[:, 0] * [-1, 1, 1])


def test_bad_input_is_named() -> None:
    with pytest.raises(ValueError, match=r"poses: expected shape \(\.\.\., 24, 3\), got \(2, 72\)"):
        mirror_aa(np.zeros((2, 72)))
    with pytest.raises(TypeError, match="poses: expected a numpy array or torch tensor, got list"):
        mirror_aa([[0.0] * 3] * 24)
    with pytest.raises(ValueError, match=r"permutation: expected a permutation of range\(14\)"):
        mirror_points(np.zeros((14, 3)), SMPL24_MIRROR)
    with pytest.raises(ValueError, match=r"points: expected shape \(\.\.\., J, 3\)"):
        mirror_points(np.zeros((14, 2)), COMMON14_MIRROR)
    with pytest.raises(ValueError, match=r"transl: expected shape \(\.\.\., 3\)"):
        mirror_translation(np.zeros(4))
