"""The measures of a prediction without a 3D reference, on constructed motion whose answers are
known: a body whose size breathes, 2D detections with exchanged left/right joints, a foot sinking
into the ground and sliding on it, a joint that accelerates."""

from __future__ import annotations

import numpy as np
import pytest

from meva.export.plausibility import (
    acceleration,
    bone_lengths,
    ground_contact,
    left_right_agreement,
)
from meva.geometry.joints import SMPL_PARENTS


def _body(frames: int) -> np.ndarray:
    """A standing SMPL-24 body, y up (metres): a random tree, then pelvis at 1 m, neck at 1.5 m,
    ankles and feet on y = 0."""
    rng = np.random.default_rng(0)
    joints = np.zeros((24, 3))
    for j, parent in enumerate(SMPL_PARENTS):
        if parent >= 0:
            joints[j] = joints[parent] + rng.uniform(-0.2, 0.2, 3)
    joints[:, 1] = np.clip(joints[:, 1] + 1.0, 0.1, 1.6)
    joints[0] = (0.0, 1.0, 0.0)
    joints[12] = (0.0, 1.5, 0.0)
    joints[[7, 8, 10, 11], 1] = 0.0
    return np.repeat(joints[None], frames, axis=0)


def test_a_body_whose_size_changes_has_bones_that_change_length() -> None:
    still = bone_lengths(_body(10))
    assert still["bone_cv_max"] == pytest.approx(0.0, abs=1e-12)
    breathing = _body(10)
    breathing[5:] *= 1.1  # half the frames 10 % larger: every bone's cv = 0.05 / 1.05
    out = bone_lengths(breathing)
    assert out["bone_cv_median"] == pytest.approx(0.05 / 1.05)
    assert out["bone_cv_max"] == pytest.approx(0.05 / 1.05)


def test_exchanged_left_and_right_detections_are_counted() -> None:
    rng = np.random.default_rng(1)
    predicted = rng.uniform(0, 500, (10, 14, 2))
    detected = np.concatenate([predicted, np.ones((10, 14, 1))], axis=-1)
    assert left_right_agreement(predicted, detected) == {"lr_swap_fraction": 0.0, "lr_pairs": 60}
    detected[:3, [0, 5]] = detected[:3, [5, 0]]  # the ankles exchanged in 3 frames
    detected[9, 6, 2] = 0.1  # a wrist not confident in one frame: that pair is not judged
    out = left_right_agreement(predicted, detected)
    assert out == {"lr_swap_fraction": pytest.approx(3 / 59), "lr_pairs": 59}


def test_a_pair_predicted_narrower_and_shifted_is_not_an_exchange() -> None:
    """Hips detected 90 px apart, predicted 48 px apart (the body's joints) and shifted 40 px:
    exchanging the detections fits better, but the pair still points the same way."""
    detected = np.zeros((1, 14, 3))
    detected[..., 2] = 1.0
    detected[0, :, 0] = np.arange(14) * 200.0  # the other pairs far apart, not exchanged
    detected[0, 2, :2], detected[0, 3, :2] = (400.0, 500.0), (490.0, 500.0)  # rhip, lhip
    predicted = detected[..., :2].copy()
    predicted[0, 2], predicted[0, 3] = (461.0, 500.0), (509.0, 500.0)
    assert left_right_agreement(predicted, detected)["lr_swap_fraction"] == 0.0
    predicted[0, 2], predicted[0, 3] = (509.0, 500.0), (461.0, 500.0)  # now reversed: exchanged
    assert left_right_agreement(predicted, detected)["lr_swap_fraction"] == pytest.approx(1 / 6)


def test_a_sinking_foot_penetrates_and_a_sliding_one_skates() -> None:
    frames = 40
    joints = _body(frames)
    translation = np.zeros((frames, 3))
    translation[:, 0] = 0.01 * np.arange(frames)  # the body slides 10 mm/frame along x
    translation[20, 1] = -0.1  # one frame 10 cm into the ground
    out = ground_contact(joints, translation)
    assert out["ground_penetration_fraction"] == pytest.approx(1 / frames)
    assert out["ground_penetration_mm_mean"] == pytest.approx(100.0)
    assert out["foot_contact_fraction"] == 1.0
    assert out["foot_skate_mm_per_frame"] == pytest.approx(10.0)
    standing = ground_contact(joints, np.zeros((frames, 3)))
    assert standing["ground_penetration_fraction"] == 0.0
    assert standing["foot_skate_mm_per_frame"] == pytest.approx(0.0, abs=1e-9)
    lifted = joints.copy()
    lifted[:, [8, 11], 1] += 0.3  # the right foot in the air: half the feet in contact
    assert ground_contact(lifted, np.zeros((frames, 3)))["foot_contact_fraction"] == 0.5


def test_acceleration_of_one_joint_is_averaged_over_the_fourteen() -> None:
    t = np.arange(10, dtype=float)
    joints = np.zeros((10, 14, 3))
    joints[:, :, 2] = 0.5 * t[:, None]  # everything moves at constant speed: no acceleration
    assert acceleration(joints, fps=30.0)["accel_mm_per_frame2"] == pytest.approx(0.0, abs=1e-9)
    joints[:, 6, 0] = 0.001 * t**2  # the right wrist: second difference 2 mm/frame²
    out = acceleration(joints, fps=30.0)
    assert out["accel_mm_per_frame2"] == pytest.approx(2.0 / 14)
    assert out["accel_m_per_s2"] == pytest.approx(0.002 / 14 * 900)
