"""The frozen random backbone: determinism, non-additive appearance, input checks."""

from __future__ import annotations

import numpy as np
import pytest

from meva.video.backbone import FrozenBackbone


def _backbone(seed: int = 0, strength: float = 0.5) -> FrozenBackbone:
    return FrozenBackbone(
        feature_dim=64,
        num_keypoints=14,
        appearance_dim=8,
        hidden_dim=128,
        num_layers=2,
        keypoint_weight=0.5,
        appearance_strength=strength,
        seed=seed,
    )


def _inputs(T: int, seed: int):
    rng = np.random.default_rng(seed)
    pose6d = rng.uniform(-1, 1, size=(T, 144))
    kp = rng.uniform(-0.8, 0.8, size=(T, 14, 2))
    return pose6d, kp


def test_same_seed_gives_bit_identical_features_and_another_seed_differs():
    pose6d, kp = _inputs(5, 0)
    a = np.random.default_rng(1).normal(size=8)
    f1 = _backbone(3)(pose6d, kp, a)
    f2 = _backbone(3)(pose6d, kp, a)
    assert f1.dtype == np.float32 and f1.shape == (5, 64)
    assert np.array_equal(f1, f2)
    assert np.abs(_backbone(4)(pose6d, kp, a) - f1).mean() > 0.1
    assert 0.2 < f1.std() < 1.0


def test_appearance_changes_features_in_a_pose_dependent_way():
    backbone = _backbone()
    pose6d, kp = _inputs(2, 2)
    rng = np.random.default_rng(3)
    a1, a2 = rng.normal(size=8), rng.normal(size=8)
    offset = backbone(pose6d, kp, a1) - backbone(pose6d, kp, a2)
    # An additive appearance offset would be the same for both frames (poses).
    assert np.abs(offset[0] - offset[1]).mean() > 0.3 * np.abs(offset).mean()
    # Strength 0 removes appearance entirely.
    off = _backbone(strength=0.0)
    np.testing.assert_array_equal(off(pose6d, kp, a1), off(pose6d, kp, a2))


def test_per_frame_appearance_and_shape_errors():
    backbone = _backbone()
    pose6d, kp = _inputs(3, 4)
    a = np.ones(8)
    np.testing.assert_array_equal(backbone(pose6d, kp, a), backbone(pose6d, kp, np.tile(a, (3, 1))))
    with pytest.raises(ValueError, match="pose6d"):
        backbone(pose6d[:, :100], kp, a)
    with pytest.raises(ValueError, match="keypoints"):
        backbone(pose6d, kp[:, :10], a)
    with pytest.raises(ValueError, match="appearance"):
        backbone(pose6d, kp, np.ones(5))
    with pytest.raises(ValueError, match="feature_dim"):
        FrozenBackbone(0, 14, 8, 16, 1, 0.5, 0.5, 0)
