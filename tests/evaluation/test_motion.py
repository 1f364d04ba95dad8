"""Within-window motion (meva.evaluation.motion) on cases with known answers."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from meva.evaluation.motion import MotionTally, plan_segments, reproduced_share
from meva.evaluation.windows import plan_windows


def _moving(rng: np.random.Generator, frames: int) -> np.ndarray:
    """Common-14 joints (T, 14, 3), metres, that move smoothly and drift (the pelvis too)."""
    t = np.arange(frames)[:, None, None] / 30.0
    base = rng.normal(scale=0.3, size=(1, 14, 3))
    phase = rng.uniform(0, 2 * np.pi, size=(1, 14, 3))
    drift = np.array([0.5, 0.0, 0.2]) * t
    return base + 0.1 * np.sin(2 * np.pi * 0.7 * t + phase) + drift


def _static_per_segment(gt: np.ndarray, segments: list[tuple[int, int]]) -> np.ndarray:
    """Each segment held at one pose: a random frame of it, shifted (steps at every seam)."""
    out = np.empty_like(gt)
    for k, (a, b) in enumerate(segments):
        out[a:b] = gt[(a + b) // 2] + 0.05 * k
    return out


def test_cut_segments_partition_the_sequence_one_per_window() -> None:
    plan = plan_windows(300, 30, 10, "cut")
    segments = plan_segments(plan)
    assert segments[0] == (0, 25) and segments[1] == (25, 45) and segments[-1][1] == 300
    assert all(a == b for (_, a), (b, _) in itertools.pairwise(segments))
    assert len(segments) == len(plan.pieces)
    # A sequence shorter than W: one segment of its own frames, not the padding.
    assert plan_segments(plan_windows(17, 30, 10, "cut")) == [(0, 17)]


def test_a_static_prediction_scores_exactly_the_ground_truths_motion() -> None:
    rng = np.random.default_rng(0)
    gt = _moving(rng, 200)
    segments = plan_segments(plan_windows(200, 30, 10, "cut"))
    tally = MotionTally()
    tally.add(_static_per_segment(gt, segments), gt, segments)
    assert tally.frames == 200 and tally.segments == len(segments)
    assert tally.gt_motion > 20.0  # the ground truth moves (mm)
    assert tally.motion_error == pytest.approx(tally.gt_motion, rel=1e-12)
    assert reproduced_share(tally.motion_error, tally.gt_motion) == pytest.approx(0.0, abs=1e-12)
    # By hand: the ground truth's mean distance from its per-segment mean, pelvis removed.
    g = gt - gt[:, 2:4].mean(axis=1, keepdims=True)
    by_hand = np.concatenate([np.linalg.norm(g[a:b] - g[a:b].mean(0), axis=-1).mean(1)
                              for a, b in segments]).mean() * 1000  # fmt: skip
    assert tally.gt_motion == pytest.approx(by_hand, rel=1e-12)


def test_a_perfect_prediction_scores_zero_even_with_a_pose_offset() -> None:
    rng = np.random.default_rng(1)
    gt = _moving(rng, 120)
    segments = plan_segments(plan_windows(120, 30, 0, "none"))
    perfect, offset = MotionTally(), MotionTally()
    perfect.add(gt.copy(), gt, segments)
    assert perfect.motion_error == pytest.approx(0.0, abs=1e-9)
    assert reproduced_share(perfect.motion_error, perfect.gt_motion) == pytest.approx(1.0)
    # A constant pose error per segment is a pose error, not a motion error.
    shifted = gt.copy()
    for k, (a, b) in enumerate(segments):
        shifted[a:b, 5] += 0.1 * (k + 1)
    offset.add(shifted, gt, segments)
    assert offset.motion_error == pytest.approx(0.0, abs=1e-9)


def test_half_the_motion_is_half_reproduced_and_the_mask_drops_frames() -> None:
    rng = np.random.default_rng(2)
    gt = _moving(rng, 90)
    segments = plan_segments(plan_windows(90, 30, 0, "none"))
    half = MotionTally()
    # Every joint's pelvis-relative motion about its segment mean, halved.
    pelvis = gt[:, 2:4].mean(axis=1, keepdims=True)
    g = gt - pelvis
    pred = g.copy()
    for a, b in segments:
        pred[a:b] = g[a:b].mean(0) + 0.5 * (g[a:b] - g[a:b].mean(0))
    half.add(pred, gt, segments)
    assert reproduced_share(half.motion_error, half.gt_motion) == pytest.approx(0.5, rel=1e-9)
    # Invalid frames are excluded (even NaN there), and so is a segment left with one frame.
    valid = np.ones(90, dtype=bool)
    valid[10:20] = False
    valid[31:60] = False  # the second segment keeps frame 30 only
    broken = pred.copy()
    broken[~valid] = np.nan
    masked = MotionTally()
    masked.add(broken, gt, segments, valid)
    assert masked.frames == 20 + 30 and masked.segments == 2
    assert np.isfinite(masked.motion_error)
    assert reproduced_share(masked.motion_error, masked.gt_motion) == pytest.approx(0.5, rel=1e-9)


def test_bad_input_is_refused() -> None:
    gt = np.zeros((10, 14, 3))
    with pytest.raises(ValueError, match="same shape"):
        MotionTally().add(np.zeros((9, 14, 3)), gt, [(0, 9)])
    with pytest.raises(ValueError, match="outside"):
        MotionTally().add(gt, gt, [(0, 11)])
    with pytest.raises(ValueError, match="valid"):
        MotionTally().add(gt, gt, [(0, 10)], valid=np.ones(9, dtype=bool))
    assert np.isnan(MotionTally().motion_error)
