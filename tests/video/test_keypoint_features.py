"""+video.features=keypoints: the 42-d keypoint vectors, the simulated detector on 3D
sequences, and the video split that carries them."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from hydra import compose, initialize_config_dir

from meva.video.dataset import VideoSequence
from meva.video.keypoint_features import (
    DETECTOR_NOISE,
    KEYPOINT_FEATURE_DIM,
    detected_keypoints,
    keypoint_vector,
)
from meva.video.sources import video_split

CONF = Path(__file__).resolve().parents[2] / "conf"


def test_the_vector_zeroes_undetected_joints_and_keeps_the_order() -> None:
    kp = np.arange(2 * 14 * 3, dtype=np.float32).reshape(2, 14, 3) + 1
    kp[1, 4, 2] = 0.0
    vec = keypoint_vector(kp)
    assert vec.shape == (2, KEYPOINT_FEATURE_DIM)
    np.testing.assert_array_equal(vec[0], kp[0].reshape(-1))
    np.testing.assert_array_equal(vec[1, 12:15], [0, 0, 0])  # joint 4: x, y, c
    np.testing.assert_array_equal(vec[1, 15:18], kp[1, 5])
    with pytest.raises(ValueError, match=r"expected \(T, 14, 3\)"):
        keypoint_vector(np.zeros((2, 13, 3)))


def _seq(name: str, occluded: np.ndarray | None = None) -> VideoSequence:
    T = 400
    kp = np.concatenate([np.zeros((T, 14, 2)), np.ones((T, 14, 1))], axis=-1)
    return VideoSequence(name=name, dataset="wild3d", fps=30.0,
                         features=np.zeros((T, 4), np.float32), kp2d=kp.astype(np.float32),
                         w_smpl=np.zeros(T, np.float32), w_3d=np.zeros(T, np.float32),
                         valid=np.ones(T, bool), occluded=occluded)  # fmt: skip


def test_the_simulated_detector_is_noisy_seeded_and_blind_where_occluded() -> None:
    occluded = np.zeros((400, 14), bool)
    occluded[:50, 3] = True
    det = detected_keypoints(_seq("a", occluded), seed=0)
    assert det[..., :2].std() == pytest.approx(DETECTOR_NOISE, rel=0.05)
    assert (det[:50, 3, 2] == 0).all() and (det[50:, 3, 2] >= 0.6).all()
    np.testing.assert_array_equal(det, detected_keypoints(_seq("a", occluded), seed=0))
    assert not np.allclose(det, detected_keypoints(_seq("b", occluded), seed=0))
    assert not np.allclose(det, detected_keypoints(_seq("a", occluded), seed=1))


def test_the_split_carries_keypoints_as_features(tmp_path: Path) -> None:
    with initialize_config_dir(str(CONF), version_base="1.3"):
        base = ["experiment=ci", f"paths.root_dir={tmp_path}"]
        kp_cfg = compose("config", overrides=[*base, "+video.features=keypoints"])
        bad = compose("config", overrides=[*base, "+video.features=pixels"])
    parts = video_split(kp_cfg, "train")
    for part in parts.values():
        for seq in part.sequences:
            assert seq.feature_dim == KEYPOINT_FEATURE_DIM
            if not seq.has_3d:  # 2D-only sequences: their own detector-like labels
                np.testing.assert_array_equal(seq.features, keypoint_vector(seq.kp2d))
            else:  # 3D sequences: a detector near the true keypoints, not the labels
                x = seq.features.reshape(-1, 14, 3)
                seen = x[..., 2] > 0
                err = np.abs(x[..., :2] - seq.kp2d[..., :2])[seen]
                assert 0 < err.mean() < 3 * DETECTOR_NOISE
    with pytest.raises(ValueError, match=r"video\.features: expected one of"):
        video_split(bad, "train")
