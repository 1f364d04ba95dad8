"""Inputs of stage=predict: unlabelled VIBE databases, OpenPose JSON folders (the three joint
sets, missing frames, several people, gaps), resampling, and the real Pose2Sim clip."""

from __future__ import annotations

import json
import logging
from pathlib import Path

import joblib
import numpy as np
import pytest

from meva.geometry.joints import COMMON14_NAMES
from meva.video.openpose import OPENPOSE_NAMES, detect_format, read_openpose_folder
from meva.video.predict_input import read_predict_input, resample, sample_frames

DATA = Path(__file__).resolve().parents[2] / ".." / "shared" / "data"
POSE2SIM = DATA / "video" / "pose2sim_single_person" / "cam03_json"


def _person(fmt: str, shift: float = 0.0, scale: float = 1.0) -> np.ndarray:
    """An upright person (J, 3) in pixels in OpenPose set ``fmt``, its joints placed by name."""
    place = {
        "Nose": (0, -70), "Neck": (0, -50), "UpperNeck": (0, -60), "HeadTop": (0, -90),
        "RShoulder": (-20, -50), "LShoulder": (20, -50), "RElbow": (-25, -25),
        "LElbow": (25, -25), "RWrist": (-28, 0), "LWrist": (28, 0), "MidHip": (0, 0),
        "RHip": (-10, 0), "LHip": (10, 0), "RKnee": (-11, 40), "LKnee": (11, 40),
        "RAnkle": (-12, 80), "LAnkle": (12, 80), "REye": (-4, -74), "LEye": (4, -74),
        "REar": (-8, -72), "LEar": (8, -72), "LBigToe": (14, 88), "LSmallToe": (18, 87),
        "LHeel": (11, 84), "RBigToe": (-14, 88), "RSmallToe": (-18, 87), "RHeel": (-11, 84),
    }  # fmt: skip
    names = OPENPOSE_NAMES[fmt]
    xy = np.array([place[n] for n in names], dtype=np.float64) * scale + [500 + shift, 500]
    return np.concatenate([xy, np.full((len(names), 1), 0.8)], axis=1)


def _write(folder: Path, frames: dict[int, list[np.ndarray]]) -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    for t, people in frames.items():
        doc = {"version": 1.3, "people": [{"pose_keypoints_2d": p.reshape(-1).tolist()}
                                          for p in people]}  # fmt: skip
        (folder / f"clip_{t:012d}_keypoints.json").write_text(json.dumps(doc))
    return folder


@pytest.mark.parametrize("fmt", ["body25", "body25b", "coco18"])
def test_each_openpose_set_is_recognised_and_mapped_to_common14_by_name(
    tmp_path: Path, fmt: str
) -> None:
    person = _person(fmt)
    folder = _write(tmp_path / fmt, {t: [person] for t in range(4)})
    track = read_openpose_folder(folder)
    assert track.format == fmt
    assert track.keypoints.shape == (4, 14, 3)
    names = OPENPOSE_NAMES[fmt]
    rank = track.keypoints[0, COMMON14_NAMES.index("rankle")]
    np.testing.assert_allclose(rank, person[names.index("RAnkle")])
    lwrist = track.keypoints[0, COMMON14_NAMES.index("lwrist")]
    np.testing.assert_allclose(lwrist[:2], [528, 500])
    neck = track.keypoints[0, COMMON14_NAMES.index("neck"), :2]
    np.testing.assert_allclose(neck, [500, 450])  # BODY_25B: the shoulders' midpoint
    headtop = track.keypoints[0, COMMON14_NAMES.index("headtop")]
    assert (headtop[2] > 0) == (fmt == "body25b")  # only BODY_25B has a head top
    np.testing.assert_array_equal(track.frame_ids, np.arange(4))
    # The box: square, centred on the keypoints' extent, 1.2 × its larger side.
    extent = person[:, :2].max(axis=0) - person[:, :2].min(axis=0)
    np.testing.assert_allclose(track.bboxes[0, 2:], [1.2 * extent.max()] * 2)


def test_body25_and_body25b_are_told_apart_by_joint_8() -> None:
    assert detect_format(_person("body25")[None], "x") == "body25"
    assert detect_format(_person("body25b")[None], "x") == "body25b"
    with pytest.raises(ValueError, match=r"17 keypoints per person; expected 25"):
        detect_format(np.zeros((1, 17, 3)), "x")


def test_missing_frames_are_filled_flagged_and_a_long_gap_is_refused(
    tmp_path: Path, caplog: pytest.LogCaptureFixture
) -> None:
    a, b = _person("body25"), _person("body25", shift=30.0)
    frames = {0: [a], 1: [a], 4: [b], 5: [b]}  # frames 2 and 3 missing (no file)
    frames[3] = []  # … and one file without a person
    with caplog.at_level(logging.WARNING):
        track = read_openpose_folder(_write(tmp_path / "gap", frames))
    np.testing.assert_array_equal(track.filled, [False, False, True, True, False, False])
    # Linear between frame 1 (shift 0) and frame 4 (shift 30): 10 and 20 pixels along.
    rank = COMMON14_NAMES.index("rankle")
    np.testing.assert_allclose(track.keypoints[2:4, rank, 0], a[11, 0] + np.array([10, 20]))
    assert (track.keypoints[2:4, :, 2] == 0).all()  # made-up frames carry no confidence
    assert "2 missing frames (longest gap 2) filled by linear interpolation" in caplog.text
    with pytest.raises(ValueError, match=r"missing for 2 consecutive frames from frame 2, more "
                                         r"than predict\.max_gap=1"):  # fmt: skip
        read_openpose_folder(tmp_path / "gap", max_gap=1)


def test_with_several_people_the_largest_track_is_kept_and_said(
    tmp_path: Path, caplog: pytest.LogCaptureFixture
) -> None:
    big, small = _person("body25", shift=0.0, scale=2.0), _person("body25", shift=400.0)
    frames = {t: [small, big] if t % 2 else [big, small] for t in range(6)}
    with caplog.at_level(logging.INFO):
        track = read_openpose_folder(_write(tmp_path / "two", frames))
    rank = COMMON14_NAMES.index("rankle")
    np.testing.assert_allclose(track.keypoints[:, rank, 0], big[11, 0])
    assert "2 people tracks; keeping the largest" in caplog.text


def test_bad_openpose_folders_fail_naming_the_problem(tmp_path: Path) -> None:
    empty = tmp_path / "empty"
    empty.mkdir()
    with pytest.raises(ValueError, match="the folder is empty"):
        read_predict_input(empty)
    other = tmp_path / "other"
    other.mkdir()
    (other / "readme.txt").write_text("x")
    with pytest.raises(ValueError, match=r"no OpenPose \*\.json files"):
        read_predict_input(other)
    broken = _write(tmp_path / "broken", {0: [_person("coco18")]})
    (broken / "clip_000000000001_keypoints.json").write_text("{not json")
    with pytest.raises(
        ValueError, match=r"clip_000000000001_keypoints\.json: not an OpenPose JSON"
    ):
        read_predict_input(broken)
    nobody = _write(tmp_path / "nobody", {0: [], 1: []})
    with pytest.raises(ValueError, match="no person detected in any of the 2 files"):
        read_predict_input(nobody)


def test_an_unlabelled_vibe_database_gives_one_input_per_video(tmp_path: Path) -> None:
    rng = np.random.default_rng(0)
    names = np.array(["a"] * 5 + ["b"] * 3)
    db = {"vid_name": names, "frame_id": np.r_[np.arange(5), np.arange(10, 13)],
          "features": rng.normal(size=(8, 6)).astype(np.float32),
          "bbox": np.tile([100.0, 200.0, 50.0, 40.0], (8, 1))}  # fmt: skip
    joblib.dump(db, tmp_path / "demo_db.pt")
    inputs = read_predict_input(tmp_path / "demo_db.pt", fps=25.0)
    assert [i.name for i in inputs] == ["a", "b"]
    assert [i.num_frames for i in inputs] == [5, 3] and inputs[1].fps == 25.0
    np.testing.assert_array_equal(inputs[1].frame_ids, [10, 11, 12])
    np.testing.assert_array_equal(inputs[1].features, db["features"][5:])
    np.testing.assert_allclose(inputs[0].bboxes[0], [100, 200, 60, 60])  # VIBE's 1.2 crop
    joblib.dump({"features": db["features"]}, tmp_path / "bad_db.pt")
    with pytest.raises(ValueError, match="needs 'vid_name' and 'features'"):
        read_predict_input(tmp_path / "bad_db.pt")


def test_features_npz_checks_shapes_and_resampling_interpolates(tmp_path: Path) -> None:
    np.savez(tmp_path / "bad.npz", features=np.zeros((4, 3)), bboxes=np.zeros((3, 4)))
    with pytest.raises(ValueError, match="key 'bboxes' has 3 rows, 'features' 4"):
        read_predict_input(tmp_path / "bad.npz")
    np.savez(tmp_path / "nan.npz", features=np.full((4, 3), np.nan))
    with pytest.raises(ValueError, match="'features' contains NaN"):
        read_predict_input(tmp_path / "nan.npz")
    feats = np.arange(10, dtype=np.float32)[:, None] * [1.0, -2.0]
    np.savez(tmp_path / "ok.npz", features=feats, fps=20.0)
    (inp,) = read_predict_input(tmp_path / "ok.npz")
    at30, positions = resample(inp, 30.0)
    assert at30.num_frames == 14 and at30.fps == 30.0
    np.testing.assert_allclose(positions[:4], [0, 2 / 3, 4 / 3, 2])
    np.testing.assert_allclose(at30.features[:, 0], positions, atol=1e-6)
    same, _ = resample(inp, 20.0)
    assert same is inp
    np.testing.assert_allclose(
        sample_frames(feats, np.array([0.5, 8.25])), [[0.5, -1.0], [8.25, -16.5]]
    )


@pytest.mark.data
@pytest.mark.skipif(not POSE2SIM.is_dir(), reason=f"needs the Pose2Sim clip at {POSE2SIM}")
def test_the_real_pose2sim_clip_reads_as_body25b() -> None:
    (inp,) = read_predict_input(POSE2SIM, fps=60.0)
    assert inp.num_frames == 100 and inp.features is None and inp.fps == 60.0
    assert not inp.filled.any()
    crop = inp.crop_keypoints()
    assert crop is not None and np.abs(crop[..., :2]).max() <= 1.0
    # Upright in the image: the head top is above (smaller y than) the ankles in every frame.
    head, ankles = inp.keypoints[:, 13, 1], inp.keypoints[:, [0, 5], 1].min(axis=1)
    assert (head < ankles).all()
