"""Real-data presets that cannot mislead (issue #15, point 4): validation off the test sets,
the refusals of the built-in body and of a missing H36M regressor, and ``video=threedpw``."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import torch
from hydra import compose, initialize_config_dir
from omegaconf import DictConfig, OmegaConf
from scipy.spatial.transform import Rotation
from video_fixtures import write_py2_pickle

from meva.config_checks import check_video_config
from meva.geometry.body import build_body_model
from meva.geometry.joints import SMPL_PARENTS
from meva.pipeline import plan_stages
from meva.plain_config import plain
from meva.video.sources import video_split
from meva.video.vibe_db import split_entries

CONF = Path(__file__).resolve().parents[2] / "conf"
V = 120  # vertices of the small SMPL-layout test body


def _cfg(*overrides: str) -> DictConfig:
    with initialize_config_dir(config_dir=str(CONF), version_base="1.3"):
        return compose("config", overrides=list(overrides))


def _smpl_files(root: Path) -> tuple[Path, Path]:
    """A small random body in SMPL's .npz layout and an H36M regressor for it."""
    rng = np.random.default_rng(0)
    owner = np.arange(V) % 24
    joints = np.cumsum(rng.normal(scale=0.15, size=(24, 3)), axis=0)
    weights = np.full((V, 24), 1e-3)
    weights[np.arange(V), owner] = 1.0
    regressor = np.zeros((24, V))
    regressor[owner, np.arange(V)] = 1.0
    kintree = np.stack([np.array([2**32 - 1, *SMPL_PARENTS[1:]], dtype=np.uint32),
                        np.arange(24, dtype=np.uint32)])  # fmt: skip
    model = root / "SMPL_NEUTRAL.npz"
    np.savez(model, v_template=joints[owner] + rng.normal(scale=0.05, size=(V, 3)),
             shapedirs=rng.normal(scale=0.01, size=(V, 3, 10)),
             posedirs=np.zeros((V, 3, 207)),
             J_regressor=regressor / regressor.sum(1, keepdims=True),
             weights=weights / weights.sum(1, keepdims=True), kintree_table=kintree,
             f=rng.integers(0, V, size=(100, 3)).astype(np.uint32))  # fmt: skip
    h36m = rng.uniform(size=(17, V))
    regressor_path = root / "J_regressor_h36m.npy"
    np.save(regressor_path, h36m / h36m.sum(axis=1, keepdims=True))
    return model, regressor_path


# ---------------------------------------------------------------------------------- vibe_db val


def test_vibe_db_validates_on_a_non_test_database_unless_told_to_select_on_test():
    video = plain(_cfg("video=vibe_db").video)
    assert split_entries(video, "val") == {
        "3dpw": {"db_split": "val", "stride": 90, "w_smpl": 1.0, "w_3d": 1.0, "valid_key": "valid"}
    }
    on_test = split_entries({**video, "select_on_test": True}, "val")
    assert list(on_test) == ["mpii3d"] and on_test["mpii3d"]["db_split"] == "test"
    assert split_entries({**video, "select_on_test": True}, "test") == video["splits"]["test"]
    originals = {**video, "splits": {**video["splits"], "val": video["val_on_test"]}}
    with pytest.raises(ValueError, match=r"video\.splits\.val\.mpii3d\.db_split=test: the "
                       r"checkpoint would be selected on a test database.*"
                       r"video\.select_on_test=true"):  # fmt: skip
        split_entries(originals, "val")
    with pytest.raises(TypeError, match=r"video\.select_on_test: expected true or false"):
        split_entries({**video, "select_on_test": "yes"}, "val")


# ---------------------------------------------------------------------------------- refusals


@pytest.mark.parametrize("video", ["vibe_db", "threedpw"])
def test_real_video_with_the_builtin_body_is_refused_naming_body_smpl(video):
    cfg = _cfg(f"video={video}")
    message = (
        rf"video={video} with body=builtin: real video databases carry SMPL labels.*use body=smpl"
    )
    with pytest.raises(ValueError, match=message):
        check_video_config(cfg)
    with pytest.raises(ValueError, match=message):
        video_split(cfg, "test")
    with pytest.raises(ValueError, match=message):
        plan_stages(cfg)


def test_h36m17_without_the_regressor_is_refused_naming_h36m_regressor_path():
    cfg = _cfg("body=smpl", "eval.joint_set=h36m17", "eval.pelvis=0")
    with pytest.raises(ValueError, match=r"eval\.joint_set=h36m17 with body=smpl and no "
                       r"body\.h36m_regressor_path.*set body\.h36m_regressor_path to "
                       r"J_regressor_h36m\.npy"):  # fmt: skip
        check_video_config(cfg)
    check_video_config(_cfg("body=smpl", "eval.joint_set=h36m17", "eval.pelvis=0",
                            "body.h36m_regressor_path=/x/J_regressor_h36m.npy"))  # fmt: skip


@pytest.mark.parametrize("video", ["vibe_db", "threedpw"])
def test_real_data_common14_without_the_regressor_is_refused(video):
    cfg = _cfg(f"video={video}", "body=smpl")
    with pytest.raises(ValueError, match=rf"eval\.joint_set=common14 on video={video} with "
                       r"body=smpl and no body\.h36m_regressor_path.*community's.*set "
                       r"body\.h36m_regressor_path to J_regressor_h36m\.npy"):  # fmt: skip
        check_video_config(cfg)
    # SMPL-24 joints need no regressor; the simulated benchmark is scored on its own body.
    check_video_config(_cfg(f"video={video}", "body=smpl", "eval.joint_set=smpl24",
                            "eval.pelvis=0"))  # fmt: skip
    check_video_config(_cfg("body=smpl"))
    check_video_config(_cfg())


# ---------------------------------------------------------------------------------- threedpw

T = 36


def _threedpw_file(rng: np.random.Generator, people: int) -> dict:
    """A 3DPW sequence file with the real file's keys, dtypes, shapes and per-person lists."""
    cam = np.tile(np.eye(4), (T, 1, 1))
    cam[:, :3, :3] = Rotation.random(T, random_state=2).as_matrix()
    cam[:, :3, 3] = rng.normal(scale=0.2, size=(T, 3)) + np.array([0.0, 0.0, 4.0])
    valid = [np.ones(T, dtype=np.int64) for _ in range(people)]
    valid[0][[5, 6]] = 0
    poses2d = []
    for _ in range(people):
        kp = np.empty((T, 3, 18))
        kp[:, 0] = rng.uniform(300, 700, size=(T, 18))
        kp[:, 1] = rng.uniform(600, 1400, size=(T, 18))
        kp[:, 2] = rng.uniform(0.5, 1.0, size=(T, 18))
        poses2d.append(kp)
    poses2d[0][9, 2] = 0.0  # a frame without a confident keypoint borrows its neighbour's box
    return {
        "sequence": "downtown_walking_00",
        "genders": ["m", "f"][:people],
        "betas": [rng.normal(size=10) for _ in range(people)],
        "betas_clothed": [rng.normal(size=10) for _ in range(people)],
        "v_template_clothed": [
            rng.normal(size=(6890, 3)).astype(np.float32) for _ in range(people)
        ],
        "poses": [rng.normal(scale=0.2, size=(T, 72)) for _ in range(people)],
        "poses_60Hz": [rng.normal(scale=0.2, size=(2 * T, 72)) for _ in range(people)],
        "trans": [rng.normal(scale=0.5, size=(T, 3)) for _ in range(people)],
        "trans_60Hz": [rng.normal(scale=0.5, size=(2 * T, 3)) for _ in range(people)],
        "jointPositions": [rng.normal(size=(T, 72)) for _ in range(people)],
        "poses2d": poses2d,
        "campose_valid": valid,
        "cam_poses": cam,
        "cam_intrinsics": np.array([[1961.0, 0.0, 540.0], [0.0, 1969.0, 960.0], [0.0, 0.0, 1.0]]),
        "img_frame_ids": np.arange(T, dtype=np.int64),
        "texture_maps": [f"texture_{p}.jpg" for p in range(people)],
    }


def test_video_threedpw_end_to_end_from_the_config(tmp_path):
    rng = np.random.default_rng(0)
    root = tmp_path / "data" / "3dpw"
    (root / "sequenceFiles" / "test").mkdir(parents=True)
    data = _threedpw_file(rng, people=2)
    write_py2_pickle(data, root / "sequenceFiles" / "test" / "downtown_walking_00.pkl")
    features = {}
    for p in range(2):
        name = f"downtown_walking_00_{p}"
        features[name] = rng.normal(size=(T, 48)).astype(np.float32)
        (root / "features" / "test").mkdir(parents=True, exist_ok=True)
        np.save(root / "features" / "test" / f"{name}.npy", features[name])
    model, regressor = _smpl_files(tmp_path)
    cfg = _cfg("video=threedpw", "body=smpl", f"paths.data_dir={tmp_path / 'data'}",
               f"body.model_path={model}", f"body.h36m_regressor_path={regressor}")  # fmt: skip
    parts = video_split(cfg, "test")
    assert list(parts) == ["3dpw"] and parts["3dpw"].stride == 90
    sequences = parts["3dpw"].sequences
    assert [s.name for s in sequences] == ["downtown_walking_00_0", "downtown_walking_00_1"]
    first = sequences[0]
    assert first.dataset == "3dpw" and first.fps == 30.0 and first.has_3d
    np.testing.assert_array_equal(first.features, features["downtown_walking_00_0"])
    np.testing.assert_array_equal(first.valid, data["campose_valid"][0] > 0)
    np.testing.assert_array_equal(first.frame_id, np.arange(T))
    # Labels: the camera-frame SMPL fit; the joints are the body's (community) common-14 of it.
    R = data["cam_poses"][:, :3, :3]
    root_world = Rotation.from_rotvec(data["poses"][0][:, :3]).as_matrix()
    root_cam = Rotation.from_rotvec(first.pose[:, :3].astype(np.float64)).as_matrix()
    np.testing.assert_allclose(root_cam, R @ root_world, atol=1e-5)
    np.testing.assert_allclose(first.betas, np.tile(data["betas"][0], (T, 1)), rtol=1e-6)
    body = build_body_model(**plain(cfg.body))
    pose = torch.from_numpy(first.pose).reshape(T, 24, 3)
    expected = body.common14(pose, torch.from_numpy(first.betas), torch.from_numpy(first.trans))
    np.testing.assert_allclose(first.joints3d, expected.numpy(), atol=1e-5)
    # 2D: OpenPose RAnkle (index 10) is common-14 rankle (0); the head top has no keypoint.
    box = first.bbox[0]
    side = box[2] * OmegaConf.select(cfg, "video.crop_scale")
    pixel = data["poses2d"][0][0, :2, 10]
    np.testing.assert_allclose(first.kp2d[0, 0, :2], 2 * (pixel - box[:2]) / side, atol=1e-5)
    assert first.kp2d[0, 0, 2] == pytest.approx(data["poses2d"][0][0, 2, 10])
    assert np.all(first.kp2d[:, 13, 2] == 0)
    np.testing.assert_array_equal(first.bbox[9], first.bbox[8])
    assert np.all(np.abs(first.kp2d[first.kp2d[..., 2] > 0][:, :2]) <= 1.0)


def test_video_threedpw_names_a_missing_feature_file(tmp_path):
    root = tmp_path / "data" / "3dpw"
    (root / "sequenceFiles" / "test").mkdir(parents=True)
    data = _threedpw_file(np.random.default_rng(1), people=1)
    write_py2_pickle(data, root / "sequenceFiles" / "test" / "downtown_walking_00.pkl")
    model, regressor = _smpl_files(tmp_path)
    cfg = _cfg("video=threedpw", "body=smpl", f"paths.data_dir={tmp_path / 'data'}",
               f"body.model_path={model}", f"body.h36m_regressor_path={regressor}")  # fmt: skip
    with pytest.raises(FileNotFoundError, match=r"features/test/downtown_walking_00_0\.npy: no "
                       r"features for 3DPW person.*\(T, D\) float32"):  # fmt: skip
        video_split(cfg, "test")


DATA = CONF.parent / ".." / "shared" / "data"


@pytest.mark.skipif(
    not (DATA / "bandai_namco" / "dataset-1" / "data").is_dir()
    or not (DATA / "cmu_mocap" / "train").is_dir(),
    reason="../shared/data/bandai_namco or cmu_mocap is absent (real mocap clips)",
)
def test_experiment_mocap_films_training_clips_for_train_and_unseen_cmu_performers_for_test(
    tmp_path,
):
    """experiment=mocap (issue #14, point 6): the simulated benchmark's training videos film the
    training corpus (here a handful of Bandai clips + the CMU training subjects), its val / test
    videos only the held-out CMU performers of each split."""
    from meva.video.synthetic import synthetic_video

    cfg = _cfg("experiment=mocap", f"paths.data_dir={DATA}", f"paths.cache_dir={tmp_path}",
               "motion.corpora.bandai.corpus.pattern=dataset-1/data/dataset-1_bow_*.bvh",
               "video.splits.train.wild3d.sequences=30", "video.splits.train.studio3d.sequences=2",
               "video.splits.train.wild2d.sequences=2", "video.splits.val.wild.sequences=7",
               "video.splits.val.studio.sequences=1", "video.splits.test.wild.sequences=7",
               "video.splits.test.studio.sequences=1")  # fmt: skip
    video = synthetic_video(cfg)
    subjects = {s: {seq.subject for part in video.split(s).values() for seq in part.sequences}
                for s in ("train", "val", "test")}  # fmt: skip
    cmu_train = {"3", "5", "6", "9", "10", "60", "61"}
    assert subjects["val"] == {"8", "12", "13"} and subjects["test"] == {"2", "7", "16"}
    assert subjects["train"] & cmu_train and subjects["train"] - cmu_train  # both corpora
    assert not subjects["train"] & (subjects["val"] | subjects["test"])
