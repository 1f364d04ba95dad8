"""stage=predict end to end at CI sizes on a random-weight model: the artifact's files, values
equal to the eval path's, the 60 → 30 → 60 fps round trip, reuse, the VIBE pickle, the BVH
re-import, and the errors for inputs the model cannot read."""

from __future__ import annotations

import importlib.util
import json
import logging
import re
import sys
from pathlib import Path

import numpy as np
import pytest
import torch
from predict_fixtures import make_video_artifact, predict_cfg

from meva import pipeline
from meva.evaluation.protocol import Protocol
from meva.export.bvh_export import BVH_UNITS_PER_METRE, CAMERA_TO_BVH
from meva.export.predict_stage import prediction_protocol
from meva.export.prediction import NPZ_KEYS
from meva.geometry.body import build_body_model
from meva.geometry.joints import SMPL24_NAMES
from meva.motion.bvh import forward_kinematics, read_bvh
from meva.plain_config import plain
from meva.safe_pickle import load_pickle
from meva.training.video_model import load_video_model
from meva.training.video_module import predict_sequence, sequence_outputs

D = 16  # experiment=ci's video.feature_dim


@pytest.fixture(scope="module")
def root(tmp_path_factory: pytest.TempPathFactory) -> Path:
    root = tmp_path_factory.mktemp("predict")
    rng = np.random.default_rng(0)
    features = rng.normal(size=(130, D)).astype(np.float32)
    boxes = np.tile([500.0, 900.0, 600.0, 600.0], (130, 1))
    np.savez(
        root / "clip30.npz",
        features=features,
        fps=30.0,
        bboxes=boxes,
        image_size=np.array([1080, 1920]),
    )
    np.savez(root / "clip60.npz", features=features[:50], fps=60.0)
    np.savez(root / "wide.npz", features=rng.normal(size=(20, D + 3)).astype(np.float32))
    return root


@pytest.fixture(scope="module")
def video(root: Path) -> tuple[str, Path]:
    return make_video_artifact(predict_cfg(root, f"predict.input={root}/clip30.npz"))


def _artifact(root: Path, cfg) -> Path:
    plan = pipeline.plan_stages(cfg)[-1]
    assert plan.stage == "predict"
    return root / "runs" / "predict" / plan.key


def test_predict_writes_every_output_and_matches_the_eval_path(root: Path, video) -> None:
    key, model_file = video
    cfg = predict_cfg(root, f"predict.input={root}/clip30.npz", "predict.vibe_pickle=true")
    pipeline.run(cfg)
    folder = _artifact(root, cfg)
    assert (folder / "DONE").is_file()
    for name in (
        "clip30.npz",
        "clip30.bvh",
        "clip30_preview.gif",
        "clip30_montage.png",
        "vibe_output.pkl",
    ):
        assert (folder / name).stat().st_size > 0, name
    out = np.load(folder / "clip30.npz")
    assert sorted(out.files) == sorted(NPZ_KEYS)
    assert out["pose"].shape == (130, 72) and out["joints3d"].shape == (130, 24, 3)
    assert out["joints3d_common14"].shape == (130, 14, 3) and out["orig_cam"].shape == (130, 4)
    assert str(out["model_key"]) == key and float(out["fps"]) == 30.0
    np.testing.assert_array_equal(out["frame_ids"], np.arange(130))
    # The same numbers as the eval stage's path on the same features.
    model, _ = load_video_model(model_file, build_body_model(**plain(cfg.body)))
    protocol = prediction_protocol(cfg)
    assert "W=12 O=10 seam=cut" in protocol.card()  # predict.overlap, not eval's stride of 8
    assert json.loads((folder / "metrics.json").read_text())["protocol"] == protocol.card()
    evaluation = prediction_protocol(predict_cfg(root, "predict.overlap=null"))
    assert evaluation == Protocol.from_mapping(plain(cfg.eval)) and evaluation.stride == 8
    features = torch.from_numpy(np.load(root / "clip30.npz")["features"])
    stitched = predict_sequence(
        model, features, protocol.window, protocol.overlap, protocol.seam, 4
    )
    ref = sequence_outputs(model.body, stitched)
    np.testing.assert_allclose(out["pose"], ref["pose_aa"].reshape(-1, 72).numpy(), atol=1e-6)
    np.testing.assert_allclose(out["joints3d"], ref["joints3d_smpl24"].numpy(), atol=1e-6)
    np.testing.assert_allclose(out["pred_cam"], ref["cam"].numpy(), atol=1e-6)
    # VIBE's layout, readable with the restricted unpickler.
    vibe = load_pickle(folder / "vibe_output.pkl")
    assert sorted(vibe) == [0]
    assert sorted(vibe[0]) == sorted(
        [
            "pred_cam",
            "orig_cam",
            "verts",
            "pose",
            "betas",
            "joints3d",
            "joints2d",
            "bboxes",
            "frame_ids",
        ]
    )
    assert vibe[0]["verts"].shape[:1] == (130,) and vibe[0]["joints2d"] is None
    np.testing.assert_array_equal(vibe[0]["pose"], out["pose"])


def test_the_bvh_reimports_to_the_predicted_joints_within_a_millimetre(root: Path, video) -> None:
    cfg = predict_cfg(root, f"predict.input={root}/clip30.npz", "predict.vibe_pickle=true")
    folder = _artifact(root, cfg)
    if not (folder / "DONE").is_file():
        pipeline.run(cfg)
    out = np.load(folder / "clip30.npz")
    motion = read_bvh(folder / "clip30.bvh")
    assert motion.num_frames == 130 and motion.fps == 30.0
    _, positions = forward_kinematics(motion)
    order = [motion.skeleton.names.index(n) for n in SMPL24_NAMES]
    bvh_joints = positions[:, order] / BVH_UNITS_PER_METRE
    # The skeleton is shaped by the mean betas; the pose and root translation are per frame.
    body = build_body_model(**plain(cfg.body))
    pose = torch.from_numpy(out["pose"]).reshape(-1, 24, 3)
    betas = torch.from_numpy(out["betas"]).mean(dim=0)
    expected = body.joints(pose, betas.expand(130, 10)).numpy() + out["transl"][:, None]
    error = np.linalg.norm(bvh_joints - expected @ CAMERA_TO_BVH.T, axis=-1)
    assert error.max() < 1e-3, f"max BVH round-trip error {error.max() * 1000:.3f} mm"
    # Upright: the head (15) is above the pelvis (0) in the BVH's y-up world for a T-pose root.
    assert motion.skeleton.offsets[15][1] > 0


def test_another_frame_rate_is_resampled_and_sampled_back(
    root: Path, video, caplog: pytest.LogCaptureFixture
) -> None:
    cfg = predict_cfg(root, f"predict.input={root}/clip60.npz", "predict.preview=false")
    with caplog.at_level(logging.INFO):
        pipeline.run(cfg)
    assert "resampled from 60 to 30 fps (50 → 25 frames" in caplog.text
    folder = _artifact(root, cfg)
    out = np.load(folder / "clip60.npz")
    assert out["pose"].shape == (50, 72) and float(out["fps"]) == 60.0
    assert read_bvh(folder / "clip60.bvh").fps == 60.0
    assert not (folder / "clip60_preview.gif").exists()
    # Even input frames are the model's frames; odd ones lie halfway between (linear in 6D,
    # so the camera, linear in the stitched outputs, is exactly the mean of its neighbours).
    cam = out["pred_cam"]
    np.testing.assert_allclose(cam[1:-1:2], (cam[0:-2:2] + cam[2::2]) / 2, atol=1e-6)
    # No boxes: orig_cam is unknown, transl is the crop camera's.
    assert np.isnan(out["orig_cam"]).all() and out["bboxes"].size == 0


def test_a_second_run_reuses_the_predict_artifact(
    root: Path, video, caplog: pytest.LogCaptureFixture
) -> None:
    cfg = predict_cfg(root, f"predict.input={root}/clip60.npz", "predict.preview=false")
    pipeline.run(cfg)
    with caplog.at_level(logging.INFO):
        pipeline.run(cfg)
    messages = [r.getMessage() for r in caplog.records if r.name == "meva.pipeline"]
    assert any(re.fullmatch(r"── predict predict-\S+: reused in \d+ s wall", m) for m in messages)
    assert any(m.startswith("── predict ") and "on predict.input=" in m for m in messages)


@pytest.mark.parametrize(
    ("name", "message"),
    [
        ("wide.npz", "features are 19-d, but the model expects D=16"),
        ("empty", "the folder is empty"),
        ("fake.mp4", "named like a video but is not one"),
        ("real.mp4", r"real\.mp4: reading a video needs .*pip install -e '\.\[video\]'"),
        ("notes.txt", "not a known input"),
        ("missing.npz", "no such file or folder"),
    ],
)
def test_inputs_the_model_cannot_read_fail_naming_the_problem(
    root: Path, video, name: str, message: str, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setitem(sys.modules, "mediapipe", None)  # as without the video extra
    (root / "empty").mkdir(exist_ok=True)
    (root / "fake.mp4").write_text("not a video")
    (root / "real.mp4").write_bytes(b"\x00\x00\x00\x18ftypmp42" + bytes(32))
    (root / "notes.txt").write_text("hello")
    cfg = predict_cfg(root, f"predict.input={root}/{name}")
    with pytest.raises((ValueError, FileNotFoundError, ImportError), match=message):
        pipeline.run(cfg)


def test_keypoint_input_is_refused_by_a_feature_model(root: Path, video) -> None:
    folder = root / "openpose"
    folder.mkdir(exist_ok=True)
    person = np.zeros((25, 3))
    person[:, 0], person[:, 1], person[:, 2] = np.arange(25) * 7.0, np.arange(25) * 11.0, 0.9
    for t in range(5):
        (folder / f"f_{t:04d}_keypoints.json").write_text(
            json.dumps({"people": [{"pose_keypoints_2d": person.reshape(-1).tolist()}]})
        )
    cfg = predict_cfg(root, f"predict.input={folder}")
    with pytest.raises(
        ValueError, match="2D keypoints only, but this model reads 16-d image features; use a model"
    ):
        pipeline.run(cfg)


def test_predict_needs_a_trained_model_and_an_input(tmp_path: Path) -> None:
    np.savez(tmp_path / "x.npz", features=np.zeros((5, D), np.float32))
    cfg = predict_cfg(tmp_path, f"predict.input={tmp_path}/x.npz")
    with pytest.raises(ValueError, match=r"is missing; train it first with `python src/run.py"):
        pipeline.run(cfg)
    with pytest.raises(ValueError, match=r"predict\.input: give the path"):
        pipeline.plan_stages(predict_cfg(tmp_path))


def test_a_keypoint_model_predicts_on_openpose_json_and_reports_its_reprojection(
    root: Path,
) -> None:
    folder = root / "openpose_kp"
    folder.mkdir(exist_ok=True)
    rng = np.random.default_rng(1)
    base = np.zeros((25, 3))
    base[:, 0] = 500 + rng.uniform(-60, 60, 25)
    base[:, 1] = 800 + rng.uniform(-200, 200, 25)
    base[:, 2] = 0.7
    for t in range(12):
        person = base + np.array([t * 2.0, 0.0, 0.0])
        (folder / f"f_{t:04d}_keypoints.json").write_text(
            json.dumps({"people": [{"pose_keypoints_2d": person.reshape(-1).tolist()}]})
        )
    overrides = (
        "+video.features=keypoints",
        f"predict.input={folder}",
        "predict.fps=60",
        "predict.image_size=[1088,1920]",
        "predict.preview=false",
    )
    cfg = predict_cfg(root, *overrides)
    make_video_artifact(cfg)
    pipeline.run(cfg)
    artifact = _artifact(root, cfg)
    out = np.load(artifact / "openpose_kp.npz")
    assert out["pose"].shape == (12, 72) and out["keypoints"].shape == (12, 14, 3)
    assert np.isfinite(out["orig_cam"]).all()  # boxes from the keypoints, size from the config
    person = json.loads((artifact / "metrics.json").read_text())["people"]["openpose_kp"]
    assert person["reprojection_px_median"] > 0
    side = out["bboxes"][:, 2].mean()
    assert person["reprojection_box_median"] == pytest.approx(
        person["reprojection_px_median"] / side, rel=0.05
    )
    # A features file has no keypoints for it.
    cfg = predict_cfg(root, "+video.features=keypoints", f"predict.input={root}/clip60.npz")
    with pytest.raises(ValueError, match=r"this model reads 2D keypoints"):
        pipeline.run(cfg)


POSE2SIM = Path(__file__).resolve().parents[2] / ".." / "shared" / "data" / "video"
POSE2SIM = POSE2SIM / "pose2sim_single_person" / "cam03_json"


def _predict_real_clip(root: Path, name: str, *inputs: str) -> dict[str, np.ndarray]:
    """Run the VIBE keypoint model on the Pose2Sim clip (``inputs``: predict.input and what it
    needs), check every output a person gets (100 frames at 60 fps) and return its npz."""
    cfg = predict_cfg(root, "+ablation=vibe", "+video.features=keypoints", *inputs,
                      "predict.vibe_pickle=true", "predict.preview_max_frames=20")  # fmt: skip
    make_video_artifact(cfg)
    pipeline.run(cfg)
    folder = _artifact(root, cfg)
    out = dict(np.load(folder / f"{name}.npz"))
    assert out["pose"].shape == (100, 72) and float(out["fps"]) == 60.0
    assert np.isfinite(out["orig_cam"]).all()
    assert read_bvh(folder / f"{name}.bvh").fps == 60.0
    for file in (f"{name}_preview.gif", f"{name}_montage.png", "vibe_output.pkl"):
        assert (folder / file).stat().st_size > 0
    person = json.loads((folder / "metrics.json").read_text())["people"][name]
    assert person["frames"] == 100 and person["reprojection_px_median"] > 0
    measures = person["plausibility"]  # meva.export.plausibility, without a 3D reference
    assert set(measures) == {"bone_cv_median", "bone_cv_max", "bone_std_mm_max",
                             "ground_penetration_fraction", "ground_penetration_mm_mean",
                             "foot_contact_fraction", "foot_skate_mm_per_frame",
                             "accel_mm_per_frame2", "accel_m_per_s2", "lr_swap_fraction",
                             "lr_pairs"}  # fmt: skip
    assert measures["lr_pairs"] > 0 and 0 <= measures["lr_swap_fraction"] <= 1
    assert all(v is not None and np.isfinite(v) for v in measures.values())
    return out


@pytest.mark.data
@pytest.mark.skipif(not POSE2SIM.is_dir(), reason=f"needs the Pose2Sim clip at {POSE2SIM}")
def test_the_real_pose2sim_clip_gives_every_output(root: Path) -> None:
    out = _predict_real_clip(root, "cam03_json", f"predict.input={POSE2SIM}", "predict.fps=60",
                             "predict.image_size=[1088,1920]")  # fmt: skip
    assert not out["filled"].any()


VIDEO = POSE2SIM.parent / "cam03.mp4"


@pytest.mark.data
@pytest.mark.skipif(
    importlib.util.find_spec("mediapipe") is None,
    reason="needs the video extra: pip install -e '.[video]' (mediapipe)",
)
@pytest.mark.skipif(not VIDEO.is_file(), reason=f"needs the Pose2Sim video at {VIDEO}")
def test_the_real_pose2sim_video_through_the_detector_gives_every_output(root: Path) -> None:
    # The frame rate and the image size come from the container: no predict.fps / image_size.
    out = _predict_real_clip(root, "cam03", f"predict.input={VIDEO}")
    assert out["keypoints"].shape == (100, 14, 3)
