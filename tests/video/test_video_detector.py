"""The video detector (meva.video.video_detector): BlazePose's 33 landmarks → common-14 by name,
pixels and confidence, missing frames repaired as in the OpenPose path, the refusal without the
extra; and, with the extra installed, the real Pose2Sim video against OpenPose's keypoints."""

from __future__ import annotations

import importlib.util
import logging
import socket
import sys
from pathlib import Path

import numpy as np
import pytest

from meva.geometry.joints import COMMON14_NAMES
from meva.video import video_detector
from meva.video.openpose import read_openpose_folder
from meva.video.predict_input import read_predict_input
from meva.video.video_detector import (
    BLAZEPOSE_NAMES,
    FULL_MODEL_FILE,
    HEADTOP_ABOVE_EARS,
    DetectorNotInstalledError,
    VideoDetections,
    blazepose_to_common14,
    landmarks_to_pixels,
    load_mediapipe,
    read_video_track,
)

CLIP = Path(__file__).resolve().parents[2] / ".." / "shared" / "data" / "video"
CLIP = CLIP / "pose2sim_single_person"
HAS_MEDIAPIPE = importlib.util.find_spec("mediapipe") is not None

# MediaPipe's PoseLandmark indices of the common-14 joints that BlazePose has, written out here
# so that a wrong name in the module's table fails.
_EXPECTED = {
    "rankle": 28, "rknee": 26, "rhip": 24, "lhip": 23, "lknee": 25, "lankle": 27,
    "rwrist": 16, "relbow": 14, "rshoulder": 12, "lshoulder": 11, "lelbow": 13, "lwrist": 15,
}  # fmt: skip


def _landmarks(frames: int = 1) -> np.ndarray:
    """(frames, 33, 3) pixels + confidence, every landmark at its own place and confidence."""
    idx = np.arange(33, dtype=np.float64)
    one = np.stack([100 + 7 * idx, 300 + 13 * idx, 0.5 + idx / 100], axis=-1)
    return np.stack([one + np.array([t, 2 * t, 0]) for t in range(frames)])


def test_the_joints_blazepose_has_map_to_common14_by_name() -> None:
    joints = _landmarks(3)
    common = blazepose_to_common14(joints)
    assert common.shape == (3, 14, 3)
    for name, index in _EXPECTED.items():
        np.testing.assert_array_equal(common[:, COMMON14_NAMES.index(name)], joints[:, index])


def test_the_neck_is_the_shoulders_midpoint_and_the_head_top_lies_above_the_ears() -> None:
    joints = _landmarks()[0]
    name = BLAZEPOSE_NAMES.index
    joints[name("left_shoulder")] = [110.0, 200.0, 0.9]
    joints[name("right_shoulder")] = [90.0, 200.0, 0.8]
    joints[name("left_ear")] = [104.0, 150.0, 0.7]
    joints[name("right_ear")] = [96.0, 150.0, 0.95]
    common = blazepose_to_common14(joints)
    np.testing.assert_allclose(common[COMMON14_NAMES.index("neck")], [100.0, 200.0, 0.8])
    # ears' midpoint (100, 150) + 0.6 · ((100, 150) − (100, 200)) = (100, 120)
    assert HEADTOP_ABOVE_EARS == 0.6
    np.testing.assert_allclose(common[COMMON14_NAMES.index("headtop")], [100.0, 120.0, 0.7])
    with pytest.raises(ValueError, match=r"must be \(\.\.\., 33, 3\)"):
        blazepose_to_common14(joints[:25])


def test_normalised_landmarks_become_pixels_with_a_visibility_threshold() -> None:
    landmarks = np.zeros((2, 33, 4))
    landmarks[0, 0] = [0.5, 0.25, -0.1, 0.7]
    landmarks[1, 0] = [0.1, 1.0, 0.0, 0.4]
    pixels = landmarks_to_pixels(landmarks, (1088, 1920))
    np.testing.assert_allclose(pixels[0, 0], [544.0, 480.0, 0.7])
    np.testing.assert_allclose(pixels[1, 0], [108.8, 1920.0, 0.0])  # under 0.5: not detected


def test_frames_without_a_detection_are_filled_and_flagged(
    monkeypatch: pytest.MonkeyPatch, caplog: pytest.LogCaptureFixture
) -> None:
    joints = _landmarks(6)
    present = np.array([True, True, False, False, True, True])
    joints[~present] = 0.0
    found = VideoDetections(joints=joints, present=present, fps=60.0, image_size=(1088, 1920))
    monkeypatch.setattr(video_detector, "detect_video", lambda *a, **k: found)
    with caplog.at_level(logging.WARNING):
        track, _ = read_video_track("clip.mp4")
    assert "2 missing frames (longest gap 2) filled" in caplog.text
    np.testing.assert_array_equal(track.filled, ~present)
    assert (track.keypoints[~present, :, 2] == 0).all()
    rankle = COMMON14_NAMES.index("rankle")
    np.testing.assert_allclose(  # halfway between frames 1 and 4: a third and two thirds
        track.keypoints[2:4, rankle, :2], joints[1, 28, :2] + [[1, 2], [2, 4]]
    )
    monkeypatch.setattr(
        video_detector,
        "detect_video",
        lambda *a, **k: VideoDetections(joints * 0, present & False, 60.0, (1088, 1920)),
    )
    with pytest.raises(ValueError, match=r"clip\.mp4: no person detected in any of the 6 frames"):
        read_video_track("clip.mp4")


def test_without_the_extra_a_video_is_refused_with_the_install_hint(
    monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    monkeypatch.setitem(sys.modules, "mediapipe", None)  # import mediapipe → ImportError
    with pytest.raises(DetectorNotInstalledError, match=r"x\.mp4: .*pip install -e '\.\[video\]'"):
        load_mediapipe("x.mp4")
    video = tmp_path / "clip.mp4"
    video.write_bytes(b"\x00\x00\x00\x18ftypmp42" + bytes(32))
    with pytest.raises(ImportError, match=r"predict\.input=.*clip\.mp4: reading a video needs"):
        read_predict_input(video)


needs_detector = pytest.mark.skipif(
    not HAS_MEDIAPIPE, reason="needs the video extra: pip install -e '.[video]' (mediapipe)"
)


@needs_detector
def test_the_landmark_names_are_mediapipes_and_the_full_model_is_in_the_wheel() -> None:
    import mediapipe

    names = tuple(p.name.lower() for p in mediapipe.solutions.pose.PoseLandmark)
    assert names == BLAZEPOSE_NAMES
    assert (Path(mediapipe.__file__).parent / FULL_MODEL_FILE).is_file()


@needs_detector
def test_a_file_opencv_cannot_read_is_refused(tmp_path: Path) -> None:
    video = tmp_path / "broken.mp4"
    video.write_bytes(b"\x00\x00\x00\x18ftypmp42" + bytes(32))
    with pytest.raises(ValueError, match=r"broken\.mp4: OpenCV"):
        read_predict_input(video)


@pytest.mark.data
@needs_detector
@pytest.mark.skipif(not CLIP.is_dir(), reason=f"needs the Pose2Sim clip at {CLIP}")
def test_the_real_video_agrees_with_openpose_without_any_network(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    def refuse(*args: object, **kwargs: object) -> None:
        raise AssertionError("the detector tried to reach the network")

    monkeypatch.setattr(socket.socket, "connect", refuse)
    monkeypatch.setattr(socket, "create_connection", refuse)
    track, found = read_video_track(CLIP / "cam03.mp4", max_frames=10)
    assert found.fps == 60.0 and found.image_size == (1088, 1920)
    assert track.keypoints.shape == (10, 14, 3) and found.present.all()
    conf = track.keypoints[..., 2]
    assert ((conf == 0) | ((conf >= 0.5) & (conf <= 1))).all() and (conf > 0).mean() > 0.8
    openpose = read_openpose_folder(CLIP / "cam03_json")
    theirs = openpose.keypoints[:10]
    both = (conf > 0) & (theirs[..., 2] > 0)
    dist = np.linalg.norm(track.keypoints[..., :2] - theirs[..., :2], axis=-1)[both]
    side = float(np.median(openpose.bboxes[:10, 2]))  # ≈ 880 px
    # Measured on all 100 frames: 15.7 px = 0.018 of the box side (docs/predict.md).
    assert np.median(dist) < 0.05 * side
