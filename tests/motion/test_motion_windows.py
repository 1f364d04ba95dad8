"""Windows for the VAE: 6D encoding, weighted sampling, determinism, validation windows."""

from __future__ import annotations

import logging

import numpy as np
import pytest
import torch
from scipy.spatial.transform import Rotation
from torch.utils.data import DataLoader

from meva.geometry.rotations import rot6d_to_rotmat
from meva.motion.clip import MotionClip
from meva.motion.windows import MotionWindows, ValidationWindows, clip_to_rot6d, whole_windows


def _clip(frames: int, name: str, seed: int = 0) -> MotionClip:
    rng = np.random.default_rng(seed)
    poses = rng.normal(scale=0.7, size=(frames, 24, 3))
    trans = np.arange(frames, dtype=float)[:, None] * np.array([1.0, 0.0, 0.0])  # x = frame index
    return MotionClip(poses, trans, 30.0, "test", name, name)


def test_rot6d_is_the_first_two_columns_joint_major() -> None:
    clip = _clip(5, "a")
    six = clip_to_rot6d(clip)
    assert six.shape == (5, 144) and six.dtype == np.float32
    mats = Rotation.from_rotvec(clip.poses.reshape(-1, 3).astype(np.float64)).as_matrix()
    expected = np.concatenate([mats[:, :, 0], mats[:, :, 1]], axis=1).reshape(5, 144)
    np.testing.assert_allclose(six, expected, atol=1e-6)


def test_clips_are_drawn_in_proportion_to_their_whole_windows(caplog) -> None:
    clips = [_clip(90, "one"), _clip(40, "short"), _clip(300, "three")]  # 1, 0, 3 windows
    np.testing.assert_array_equal(whole_windows(clips, 90), [1, 0, 3])
    with caplog.at_level(logging.WARNING):
        data = MotionWindows(clips, window=90, epoch_size=4000, seed=1)
    assert "short" in caplog.text
    picks = np.array([data[i]["clip"] for i in range(len(data))])
    assert set(picks) == {0, 2}
    assert abs((picks == 2).mean() - 0.75) < 0.03
    starts = np.array([data[i]["start"] for i in range(len(data)) if picks[i] == 2])
    assert starts.min() == 0 and starts.max() == 300 - 90  # every valid start, inclusive
    assert all(data[i]["start"] == 0 for i in range(len(data)) if picks[i] == 0)


def test_windows_are_deterministic_per_seed_and_epoch_and_slice_the_clip() -> None:
    clips = [_clip(200, "a", 1), _clip(150, "b", 2)]
    data = MotionWindows(clips, window=30, epoch_size=64, seed=7)
    first = [data[i] for i in range(8)]
    again = MotionWindows(clips, window=30, epoch_size=64, seed=7)
    assert all(torch.equal(x["rot6d"], again[i]["rot6d"]) for i, x in enumerate(first))
    data.set_epoch(1)
    assert any(data[i]["start"] != first[i]["start"] for i in range(8))
    item = first[0]
    six = clip_to_rot6d(clips[item["clip"]])
    np.testing.assert_array_equal(item["rot6d"].numpy(), six[item["start"] : item["start"] + 30])
    np.testing.assert_array_equal(item["trans"][:, 0].numpy(), np.arange(30) + item["start"])
    batch = next(iter(DataLoader(data, batch_size=16)))
    assert batch["rot6d"].shape == (16, 30, 144) and batch["rot6d"].dtype == torch.float32


def test_time_reversal_reverses_whole_windows_at_the_configured_rate() -> None:
    clips = [_clip(120, "a")]
    always = MotionWindows(clips, window=30, epoch_size=20, time_reverse_prob=1.0)
    for i in range(20):
        item = always[i]
        assert item["reversed"]
        np.testing.assert_array_equal(
            item["trans"][:, 0].numpy(), item["start"] + np.arange(29, -1, -1)
        )
    half = MotionWindows(clips, window=30, epoch_size=2000, time_reverse_prob=0.5)
    assert abs(np.mean([half[i]["reversed"] for i in range(2000)]) - 0.5) < 0.05
    never = MotionWindows(clips, window=30, epoch_size=50)
    assert not any(never[i]["reversed"] for i in range(50))


def test_bad_inputs_fail_clearly() -> None:
    with pytest.raises(ValueError, match="none of the 1 clips has 90 frames"):
        MotionWindows([_clip(50, "a")], window=90)
    with pytest.raises(ValueError, match="epoch_size"):
        MotionWindows([_clip(100, "a")], window=90, epoch_size=0)
    with pytest.raises(ValueError, match="time_reverse_prob"):
        MotionWindows([_clip(100, "a")], window=90, time_reverse_prob=1.5)
    with pytest.raises(IndexError):
        MotionWindows([_clip(100, "a")], window=90, epoch_size=3)[3]
    with pytest.raises(ValueError, match="joint_offset_std"):
        MotionWindows([_clip(100, "a")], window=90, joint_offset_std=-0.1)


def test_joint_offsets_turn_each_body_joint_by_one_rotation_for_the_whole_window() -> None:
    clip = _clip(120, "a")
    plain = MotionWindows([clip], window=30, epoch_size=8, seed=3)
    jittered = MotionWindows([clip], window=30, epoch_size=8, seed=3, joint_offset_std=0.3)
    angles = []
    for i in range(8):
        a, b = plain[i], jittered[i]
        assert a["start"] == b["start"]  # the offsets do not change which window is drawn
        ra = rot6d_to_rotmat(a["rot6d"].reshape(30, 24, 6).double())
        rb = rot6d_to_rotmat(b["rot6d"].reshape(30, 24, 6).double())
        delta = rb @ ra.transpose(-1, -2)  # Δ = R' · R⁻¹, per frame and joint
        torch.testing.assert_close(delta, delta[:1].expand_as(delta), atol=1e-5, rtol=0)
        torch.testing.assert_close(
            delta[:, 0], torch.eye(3, dtype=torch.float64).expand(30, 3, 3), atol=1e-6, rtol=0
        )  # the root is left to RR
        cos = ((delta[0, 1:].diagonal(dim1=-2, dim2=-1).sum(-1) - 1) / 2).clamp(-1, 1)
        angles.append(torch.arccos(cos))
        assert torch.equal(jittered[i]["rot6d"], b["rot6d"])  # deterministic per (seed, epoch, i)
    angles = torch.cat(angles)
    # |ω| of a 3-D Gaussian with σ = 0.3 has mean σ·sqrt(8/π) ≈ 0.479 rad.
    assert 0.40 < angles.mean().item() < 0.56
    assert not torch.equal(jittered[0]["rot6d"], jittered[1]["rot6d"])


def test_validation_windows_are_non_overlapping_from_the_start() -> None:
    clips = [_clip(250, "a"), _clip(60, "short"), _clip(180, "b")]
    val = ValidationWindows(clips, window=90)
    assert [(v["clip"], v["start"]) for v in val] == [(0, 0), (0, 90), (2, 0), (2, 90)]
    covered = ValidationWindows(clips, window=90, cover_tail=True)
    assert [(v["clip"], v["start"]) for v in covered] == [
        (0, 0),
        (0, 90),
        (0, 160),
        (2, 0),
        (2, 90),
    ]
    assert all(not v["reversed"] and v["rot6d"].shape == (90, 144) for v in covered)


def test_clip_weights_set_each_clips_share_of_the_windows() -> None:
    clips = [_clip(60, "a"), _clip(120, "b", seed=1)]  # 2 and 4 whole windows of 30
    plain = MotionWindows(clips, window=30, epoch_size=3000, seed=0)
    weighted = MotionWindows(clips, window=30, epoch_size=3000, seed=0, clip_weights=[4.0, 0.5])
    share_a = np.mean([plain[i]["clip"] == 0 for i in range(3000)])
    weighted_a = np.mean([weighted[i]["clip"] == 0 for i in range(3000)])
    assert abs(share_a - 1 / 3) < 0.03  # proportional to whole windows
    assert abs(weighted_a - 0.8) < 0.03  # 2·4 / (2·4 + 4·0.5)
    with pytest.raises(ValueError, match="clip_weights: expected 2 non-negative"):
        MotionWindows(clips, window=30, clip_weights=[1.0, -1.0])
    with pytest.raises(ValueError, match="clip_weights: expected 2"):
        MotionWindows(clips, window=30, clip_weights=[1.0])
    with pytest.raises(ValueError, match="weight 0"):
        MotionWindows(clips, window=30, clip_weights=[0.0, 0.0])
