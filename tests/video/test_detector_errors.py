"""The measured detector error model: its numbers' derivation, its samples' statistics against
the stated ones, the definitional offsets, the measuring functions on constructed tracks, and the
OpenPose measures re-measured on the real Pose2Sim clip."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest

from meva.geometry.joints import COMMON14_NAMES
from meva.video.detector_errors import (
    CLIP_CONFIDENCE_QUANTILES,
    CLIP_CORRELATION_SECONDS,
    CLIP_SPREAD_MEDIAN,
    CLIP_WHITE,
    LR_PAIRS,
    REAL_DETECTOR,
    coco_spread_profile,
    detector_joints_3d,
    measure_disagreement,
    measure_track,
)
from meva.video.noise import correlated_noise

DATA = Path(__file__).resolve().parents[2] / ".." / "shared" / "data"
POSE2SIM = DATA / "video" / "pose2sim_single_person" / "cam03_json"
J = {name: i for i, name in enumerate(COMMON14_NAMES)}


def test_coco_profile_is_cocos_sigmas_on_common14() -> None:
    coco = coco_spread_profile()
    assert coco[J["lwrist"]] == coco[J["rwrist"]] == 0.062
    assert coco[J["lhip"]] == coco[J["rhip"]] == 0.107
    assert coco[J["lankle"]] == 0.089 and coco[J["rknee"]] == 0.087
    assert coco[J["neck"]] == pytest.approx(0.079 / math.sqrt(2))
    assert math.isnan(coco[J["headtop"]])


def test_the_real_models_spread_is_cocos_profile_at_the_clips_level() -> None:
    spread = np.asarray(REAL_DETECTOR.spread)
    coco = coco_spread_profile()
    assert np.median(spread[:13]) == pytest.approx(CLIP_SPREAD_MEDIAN, abs=1e-5)
    # COCO's ratios survive: hips / wrists = 0.107 / 0.062.
    assert spread[J["rhip"]] / spread[J["rwrist"]] == pytest.approx(0.107 / 0.062, rel=2e-3)
    assert np.allclose(spread[:13] / coco[:13], spread[0] / coco[0], rtol=2e-3)
    assert spread[J["headtop"]] == pytest.approx(2.58 * CLIP_SPREAD_MEDIAN, abs=1e-5)
    assert REAL_DETECTOR.hip_lateral_m == pytest.approx((0.126 - 0.086) / 2 * 1.635, abs=1e-4)
    assert REAL_DETECTOR.swap_fraction == pytest.approx(3 / 1050, abs=1e-5)


def _many(model, fps: float, sequences: int = 300, frames: int = 240, seed: int = 0):
    rng = np.random.default_rng(seed)
    truth = np.zeros((frames, 14, 2))
    return [model.detect(truth, fps, rng, unit=1.0) for _ in range(sequences)]


def test_sampled_errors_reproduce_the_stated_spread_and_correlation_time() -> None:
    fps = 30.0
    runs = _many(dataclasses.replace(REAL_DETECTOR, swap_fraction=0.0), fps)
    error = np.stack([r.error for r in runs])  # (S, T, 14, 2), box sides (unit=1)
    spread = np.asarray(REAL_DETECTOR.spread)
    want = np.sqrt(REAL_DETECTOR.bias**2 + spread**2 + REAL_DETECTOR.white**2)
    got = error.std(axis=(0, 1, 3))
    assert np.allclose(got, want, rtol=0.06), (got, want)
    # The fluctuation alone (no bias, no jitter): its lag-k autocorrelation is exp(-k / (τ fps)).
    alone = dataclasses.replace(REAL_DETECTOR, bias=0.0, white=0.0, swap_fraction=0.0)
    fluct = np.stack([r.error for r in _many(alone, fps, sequences=200)])
    for k in (1, 3, 6):
        lag = (fluct[:, :-k] * fluct[:, k:]).mean(axis=(0, 1, 3)) / (fluct**2).mean(axis=(0, 1, 3))
        assert np.allclose(lag, math.exp(-k / (CLIP_CORRELATION_SECONDS * fps)), atol=0.04), k


def test_sampled_dropouts_swaps_and_confidences_reproduce_the_stated_ones() -> None:
    model = dataclasses.replace(REAL_DETECTOR, swap_fraction=0.02)
    for fps in (25.0, 60.0):
        runs = _many(model, fps, sequences=200, frames=int(20 * fps))
        dropped = np.stack([r.dropped for r in runs])
        assert dropped.mean() == pytest.approx(model.dropout_fraction, rel=0.08)
        lengths = _run_lengths(dropped)
        assert np.mean(lengths) / fps == pytest.approx(model.dropout_seconds, rel=0.08)
        swapped = np.stack([r.swapped for r in runs])
        assert swapped.mean() == pytest.approx(0.02, rel=0.12)
        assert np.mean(_run_lengths(swapped)) / fps == pytest.approx(model.swap_seconds, rel=0.15)
    # A swap exchanges the pair's confidences too: look at the confidences without swaps.
    runs = _many(REAL_DETECTOR, 60.0, sequences=200, frames=1200)
    conf = np.stack([r.keypoints[..., 2] for r in runs])
    seen = ~np.stack([r.dropped for r in runs])
    table = np.asarray(CLIP_CONFIDENCE_QUANTILES)
    for j in range(14):
        # The share of samples below the table's 10th, 50th, 90th percentile is 0.1, 0.5, 0.9.
        below = (conf[..., j][seen[..., j]][:, None] < table[j, [1, 5, 9]]).mean(axis=0)
        assert np.allclose(below, [0.1, 0.5, 0.9], atol=0.012), (COMMON14_NAMES[j], below)
    assert (conf[~seen] == 0).all()


def _run_lengths(flags: np.ndarray) -> list[int]:
    """Lengths of the True runs along axis 1 of (S, T, N), runs cut by the sequence's ends."""
    out = []
    for seq in flags:
        for column in seq.T:
            edges = np.diff(np.concatenate([[0], column.astype(int), [0]]))
            out += list(np.nonzero(edges == -1)[0] - np.nonzero(edges == 1)[0])
    return out


def test_a_swap_exchanges_the_pairs_detections() -> None:
    model = dataclasses.replace(REAL_DETECTOR, swap_fraction=0.5, dropout_fraction=0.0)
    truth = np.random.default_rng(1).normal(size=(200, 14, 2))
    out = model.detect(truth, 30.0, np.random.default_rng(2), unit=1.0)
    noisy = truth + out.error
    assert out.swapped.any() and (~out.swapped).any()
    for p, (right, left) in enumerate(LR_PAIRS):
        rows = out.swapped[:, p]
        assert np.allclose(out.keypoints[rows, right, :2], noisy[rows, left])
        assert np.allclose(out.keypoints[~rows, right, :2], noisy[~rows, right])
    others = [J["neck"], J["headtop"]]
    assert np.allclose(out.keypoints[:, others, :2], noisy[:, others])


def test_definitional_offsets_move_the_hips_out_and_the_neck_to_the_shoulders() -> None:
    rng = np.random.default_rng(3)
    joints = rng.normal(size=(5, 14, 3))
    out = detector_joints_3d(joints, REAL_DETECTOR)
    width = np.linalg.norm(joints[:, J["lhip"]] - joints[:, J["rhip"]], axis=-1)
    wider = np.linalg.norm(out[:, J["lhip"]] - out[:, J["rhip"]], axis=-1)
    assert np.allclose(wider - width, 2 * REAL_DETECTOR.hip_lateral_m)
    assert np.allclose(
        out[:, J["neck"]], (joints[:, J["lshoulder"]] + joints[:, J["rshoulder"]]) / 2
    )
    assert np.allclose(out[:, J["headtop"]], joints[:, J["headtop"]])  # head_top_m = 0
    limbs = [j for j in range(14) if j not in (J["lhip"], J["rhip"], J["neck"])]
    assert np.array_equal(out[:, limbs], joints[:, limbs])
    taller = detector_joints_3d(joints, dataclasses.replace(REAL_DETECTOR, head_top_m=0.1))
    step = np.linalg.norm(taller[:, J["headtop"]] - out[:, J["headtop"]], axis=-1)
    assert np.allclose(step, 0.1)


def test_measuring_constructed_tracks_recovers_their_parameters() -> None:
    rng = np.random.default_rng(4)
    frames, side = 4000, 500.0
    base = rng.uniform(100, 400, size=(1, 14, 2))
    white = base + 0.004 * side * rng.standard_normal((frames, 14, 2))
    track = np.concatenate([white, np.full((frames, 14, 1), 0.7)], axis=-1)
    track[100:110, 3, 2] = 0.0  # one run of 10 undetected frames
    track[500, 8, :2], track[500, 9, :2] = track[500, 9, :2].copy(), track[500, 8, :2].copy()
    stats = measure_track(track, np.full(frames, side))
    assert stats["white"] == pytest.approx(0.004, rel=0.05)
    assert stats["dropout_runs"] == [10] and stats["dropout_fraction"] == 10 / (frames * 14)
    assert stats["confidence_quantiles"][0] == pytest.approx(np.full(11, 0.7))
    # The swapped frame is found; jitter alone swaps nothing else (the pair is far apart).
    assert stats["swaps"] >= 1 and stats["swaps"] <= 3
    # Two detectors: the same truth, each with a bias and an AR(1) error of 0.01, τ = 9 frames.
    truth = base + np.cumsum(rng.normal(scale=0.5, size=(frames, 14, 2)), axis=0)
    a = truth + side * (0.01 * correlated_noise(rng, (frames, 14, 2), 1.0, 9.0) + 0.02)
    b = truth + side * 0.01 * correlated_noise(rng, (frames, 14, 2), 1.0, 9.0)
    conf = np.ones((frames, 14, 1))
    found = measure_disagreement(np.concatenate([a, conf], -1), np.concatenate([b, conf], -1),
                                 np.full(frames, side), fps=60.0)  # fmt: skip
    assert np.allclose(found["spread"], 0.01, rtol=0.08)
    assert found["correlation_seconds"] == pytest.approx(9.0 / 60.0, rel=0.15)
    assert found["bias"] == pytest.approx(0.0, abs=0.002)  # the same offset on every joint


def test_bad_models_and_inputs_are_refused_naming_the_field() -> None:
    with pytest.raises(ValueError, match="spread"):
        dataclasses.replace(REAL_DETECTOR, spread=(0.01,) * 13)
    with pytest.raises(ValueError, match="correlation_seconds"):
        dataclasses.replace(REAL_DETECTOR, correlation_seconds=0.0)
    with pytest.raises(ValueError, match="confidence_quantiles"):
        dataclasses.replace(REAL_DETECTOR, confidence_quantiles=((0.5, 0.4),) * 14)
    with pytest.raises(ValueError, match="keypoints"):
        REAL_DETECTOR.detect(np.zeros((10, 17, 2)), 30.0, np.random.default_rng(0))
    with pytest.raises(ValueError, match="fps"):
        REAL_DETECTOR.detect(np.zeros((10, 14, 2)), 0.0, np.random.default_rng(0))


@pytest.mark.data
@pytest.mark.skipif(not POSE2SIM.is_dir(), reason=f"needs the Pose2Sim clip at {POSE2SIM}")
def test_the_openpose_numbers_are_the_real_clips() -> None:
    from meva.video.openpose import read_openpose_folder

    track = read_openpose_folder(POSE2SIM)
    stats = measure_track(track.keypoints, track.bboxes[:, 2])
    assert stats["white"] == pytest.approx(CLIP_WHITE, abs=5e-6)
    assert np.allclose(stats["confidence_quantiles"], CLIP_CONFIDENCE_QUANTILES, atol=5e-4)
    assert stats["dropout_fraction"] == 0.0 and stats["swaps"] == 0
    assert stats["swap_pair_frames"] == 588
