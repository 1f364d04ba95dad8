"""VIBE-format databases: joblib files written with joblib.dump, read back safely and validated."""

from __future__ import annotations

import os
import pickle
from pathlib import Path

import numpy as np
import pytest
import torch
from video_fixtures import write_vibe_db

from meva.safe_pickle import UnsafePickleError
from meva.video.dataset import collate_windows, mixed_training_set
from meva.video.joblib_reader import load_pickled
from meva.video.vibe_db import (
    JOINT_NAMES,
    db_sequences,
    read_vibe_db,
    to_common14,
    vibe_split,
)


def _threedpw_db(rng: np.random.Generator, lengths=(100, 60), D: int = 2048) -> dict:
    """A 3DPW-format database: common-14 2D joints in pixels, 14 test joints in metres."""
    n = sum(lengths)
    names = np.concatenate([np.full(k, f"downtown_walk_00_{i}") for i, k in enumerate(lengths)])
    return {
        "vid_name": names,
        "frame_id": np.concatenate([np.arange(k) for k in lengths]),
        "features": rng.normal(size=(n, D)).astype(np.float32),
        "joints2D": np.concatenate(
            [rng.uniform(400, 600, size=(n, 14, 2)), rng.uniform(0.5, 1, size=(n, 14, 1))], axis=2
        ),
        "joints3D": rng.normal(scale=0.3, size=(n, 14, 3)),
        "pose": rng.normal(scale=0.2, size=(n, 72)),
        "shape": rng.normal(size=(n, 10)),
        "bbox": np.column_stack(
            [np.full(n, 500.0), np.full(n, 480.0), np.full(n, 250.0), np.full(n, 250.0)]
        ),
        "valid": (np.arange(n) % 7 != 0).astype(np.float64),
    }


@pytest.mark.parametrize("compress", [0, 3, ("gzip", 3), ("bz2", 1), ("xz", 1)])
def test_threedpw_db_round_trip_sequences_keypoints_and_valid_mask(tmp_path, compress):
    rng = np.random.default_rng(0)
    db = _threedpw_db(rng)
    path = write_vibe_db(tmp_path / "3dpw_test_db.pt", db, compress)
    loaded = read_vibe_db(path, "3dpw")
    np.testing.assert_array_equal(loaded["features"], db["features"])
    if compress == 0:
        assert isinstance(loaded["features"], np.memmap)  # not read into RAM
    seqs = db_sequences(
        loaded,
        path,
        "3dpw",
        crop_scale=1.2,
        w_smpl=1.0,
        w_3d=1.0,
        openpose_fallback=True,
        valid_key="valid",
    )
    assert [s.name for s in seqs] == ["downtown_walk_00_0", "downtown_walk_00_1"]
    assert [s.num_frames for s in seqs] == [100, 60]
    second = seqs[1]
    np.testing.assert_array_equal(second.features, db["features"][100:])
    # Crop normalisation: 2·(p − c) / (1.2·w).
    expected = 2 * (db["joints2D"][100:, :, :2] - [500.0, 480.0]) / (1.2 * 250.0)
    np.testing.assert_allclose(second.kp2d[..., :2], expected, rtol=1e-5, atol=1e-6)
    np.testing.assert_allclose(second.kp2d[..., 2], db["joints2D"][100:, :, 2], rtol=1e-6)
    np.testing.assert_allclose(second.joints3d, db["joints3D"][100:], rtol=1e-6)
    np.testing.assert_array_equal(second.valid, db["valid"][100:] > 0)
    assert second.valid.sum() < 60 and np.all(second.w_smpl == 1.0)
    np.testing.assert_array_equal(second.frame_id, np.arange(60))


def test_spin_joints_map_to_common14_with_openpose_fallback():
    spin = JOINT_NAMES["spin"]
    joints = np.zeros((1, 49, 3))
    joints[0, spin.index("rankle")] = [1, 2, 1]
    joints[0, spin.index("OP RAnkle")] = [9, 9, 1]
    joints[0, spin.index("OP LAnkle")] = [3, 4, 0.8]  # the GT lankle is missing (confidence 0)
    out = to_common14(joints, "spin", openpose_fallback=True)
    np.testing.assert_array_equal(out[0, 0], [1, 2, 1])  # GT wins over OpenPose
    np.testing.assert_allclose(out[0, 5], [3, 4, 0.8])  # OpenPose fills the gap
    assert out[0, 13, 2] == 0  # no head top anywhere
    np.testing.assert_array_equal(to_common14(joints, "spin", openpose_fallback=False)[0, 5], 0)
    penn = to_common14(np.ones((2, 13, 3)), "pennaction", openpose_fallback=True)
    assert np.all(penn[:, 12] == 0) and np.all(penn[:, [0, 13]] == 1)  # no neck in PennAction


def test_mpii3d_spin49_and_insta_crop_coordinates(tmp_path):
    rng = np.random.default_rng(1)
    n = 30
    spin3d = rng.normal(scale=0.3, size=(n, 49, 4))
    db = {
        "vid_name": np.array(["S1_seq1_0"] * n, dtype="S"),
        "features": rng.normal(size=(n, 16)).astype(np.float32),
        "joints2D": rng.uniform(0, 500, size=(n, 49, 3)),
        "joints3D": spin3d,
        "bbox": np.tile([250.0, 250.0, 200.0, 200.0], (n, 1)),
    }
    path = write_vibe_db(tmp_path / "mpii3d_train_db.pt", db)
    (seq,) = db_sequences(read_vibe_db(path, "mpii3d"), path, "mpii3d", 1.2, 0.0, 1.0, True, None)
    assert seq.name == "S1_seq1_0" and seq.pose is None and np.all(seq.w_smpl == 0)
    np.testing.assert_allclose(seq.joints3d, spin3d[:, 25:39, :3], rtol=1e-6)
    insta = {
        "vid_name": np.array(["v"] * n),
        "features": np.zeros((n, 16), np.float32),
        "joints2D": np.tile([[112.0, 0.0, 1.0]], (n, 25, 1)),
    }
    path = write_vibe_db(tmp_path / "insta_train_db.pt", insta)
    (seq,) = db_sequences(read_vibe_db(path, "insta"), path, "insta", 1.2, 0.0, 0.0, True, None)
    np.testing.assert_allclose(seq.kp2d[0, 0], [0.0, -1.0, 1.0])  # 2·x/224 − 1
    assert seq.joints3d is None


def test_missing_key_wrong_lengths_nan_and_millimetres_name_file_and_key(tmp_path):
    rng = np.random.default_rng(2)
    db = _threedpw_db(rng, D=8)
    no_features = {k: v for k, v in db.items() if k != "features"}
    path = write_vibe_db(tmp_path / "a_db.pt", no_features)
    with pytest.raises(ValueError, match=r"a_db\.pt.*missing key 'features'"):
        read_vibe_db(path, "3dpw")
    short = dict(db, bbox=db["bbox"][:-3])
    path = write_vibe_db(tmp_path / "b_db.pt", short)
    with pytest.raises(
        ValueError, match=r"b_db\.pt.*key 'bbox' has 157 rows but 'vid_name' has 160"
    ):
        read_vibe_db(path, "3dpw")
    nan = dict(db, features=db["features"].copy())
    nan["features"][5, 3] = np.nan
    path = write_vibe_db(tmp_path / "c_db.pt", nan)
    with pytest.raises(ValueError, match=r"c_db\.pt.*key 'features' contains NaN"):
        read_vibe_db(path, "3dpw")
    path = write_vibe_db(tmp_path / "d_db.pt", dict(db, joints3D=db["joints3D"] * 1000))
    with pytest.raises(ValueError, match=r"d_db\.pt.*'joints3D' looks like millimetres"):
        read_vibe_db(path, "3dpw")
    path = write_vibe_db(tmp_path / "e_db.pt", dict(db, joints2D=db["joints2D"][:, :13]))
    with pytest.raises(ValueError, match=r"e_db\.pt.*'joints2D' must have 14 joints"):
        read_vibe_db(path, "3dpw")
    with pytest.raises(FileNotFoundError, match=r"nowhere_db\.pt"):
        read_vibe_db(tmp_path / "nowhere_db.pt", "3dpw")


class _Exploit:
    """Unpickling this would run a shell command."""

    def __reduce__(self):
        return (os.system, ("echo pwned > pwned.txt",))


@pytest.mark.parametrize("compress", [0, 3])
def test_a_db_importing_anything_beyond_numpy_is_refused_naming_file_key_and_global(
    tmp_path, compress, monkeypatch
):
    monkeypatch.chdir(tmp_path)
    db = _threedpw_db(np.random.default_rng(3), D=8)
    db["features"] = _Exploit()
    path = write_vibe_db(tmp_path / "evil_db.pt", db, compress)
    with pytest.raises(UnsafePickleError, match=r"evil_db\.pt.*system.*key 'features'"):
        read_vibe_db(path, "3dpw")
    assert not (tmp_path / "pwned.txt").exists()
    # A plain pickle with a forbidden class inside a list is refused too.
    with (tmp_path / "evil.pkl").open("wb") as f:
        pickle.dump({"poses": [np.zeros(3), torch.zeros(2)]}, f)
    with pytest.raises(UnsafePickleError, match=r"evil\.pkl.*torch.*key 'poses'"):
        load_pickled(tmp_path / "evil.pkl")


def test_vibe_split_windows_each_dataset_at_its_stride(tmp_path):
    rng = np.random.default_rng(4)
    write_vibe_db(tmp_path / "3dpw_train_db.pt", _threedpw_db(rng, lengths=(200,), D=8))
    n = 180
    penn = {
        "vid_name": np.array(["p0"] * n),
        "features": rng.normal(size=(n, 8)).astype(np.float32),
        "joints2D": rng.uniform(0, 100, size=(n, 13, 3)),
        "bbox": np.tile([50.0, 50, 80, 80], (n, 1)),
    }
    write_vibe_db(tmp_path / "pennaction_train_db.pt", penn)
    cfg = {
        "name": "vibe_db",
        "db_dir": str(tmp_path),
        "data_2d_ratio": 0.6,
        "tail_window": False,
        "crop_scale": 1.2,
        "openpose_fallback": True,
        "mmap": True,
        "splits": {
            "train": {
                "pennaction": {
                    "db_split": "train",
                    "stride": 22,
                    "w_smpl": 0.0,
                    "w_3d": 0.0,
                    "valid_key": None,
                },
                "3dpw": {
                    "db_split": "train",
                    "stride": 45,
                    "w_smpl": 1.0,
                    "w_3d": 1.0,
                    "valid_key": None,
                },
            }
        },
    }
    parts = vibe_split(cfg, "train")
    assert not parts["pennaction"].has_3d and parts["3dpw"].has_3d
    dataset, sampler = mixed_training_set(list(parts.values()), 90, 8, 0.6, 1, 0, tail=False)
    # PennAction: 180 frames at stride 22 → starts 0..88 (5 windows); 3DPW: 200 at 45 → 3.
    assert (sampler.num_2d, sampler.num_3d) == (5, 3)
    loader = torch.utils.data.DataLoader(dataset, batch_sampler=sampler, collate_fn=collate_windows)
    batch = next(iter(loader))
    assert torch.all(batch["w_3d"][:4] == 0) and torch.all(batch["w_3d"][4:] == 1)


def test_the_config_groups_compose_and_build(tmp_path):
    from hydra import compose, initialize_config_dir

    from meva.video.sources import video_split
    from meva.video.synthetic import SyntheticVideoConfig

    conf = Path(__file__).resolve().parents[2] / "conf"
    write_vibe_db(
        tmp_path / "mpii3d_test_db.pt",
        {
            "vid_name": np.array(["TS1"] * 100),
            "features": np.zeros((100, 8), np.float32),
            "joints2D": np.ones((100, 49, 3)),
            "joints3D": np.zeros((100, 49, 3)),
            "bbox": np.tile([100.0, 100, 50, 50], (100, 1)),
        },
    )
    with initialize_config_dir(config_dir=str(conf), version_base=None):
        # The originals' validation on MPI-INF-3DHP test, behind its switch; the body and
        # regressor paths satisfy the real-data checks (vibe_split builds no body).
        cfg = compose("config", overrides=["video=vibe_db", f"video.db_dir={tmp_path}",
                                           "video.select_on_test=true", "body=smpl",
                                           "body.h36m_regressor_path=/unused.npy"])  # fmt: skip
        synthetic_cfg = compose("config").video
    parts = video_split(cfg, "val")
    assert list(parts) == ["mpii3d"] and parts["mpii3d"].sequences[0].num_frames == 100
    config = SyntheticVideoConfig.from_cfg(synthetic_cfg)
    assert set(config.splits) == {"train", "val", "test"} and config.data_2d_ratio == 0.6
