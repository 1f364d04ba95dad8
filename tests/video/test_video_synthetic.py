"""The simulated benchmark: label consistency, corruption, determinism, cache, subject splits."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest
import torch
from omegaconf import OmegaConf
from video_fixtures import toy_clip

from meva.geometry.body import BodyModel
from meva.geometry.rotations import aa_to_rotmat
from meva.video import synthetic
from meva.video.camera import (
    CameraIntrinsics,
    bbox_from_keypoints,
    fit_weak_perspective,
    normalize_to_crop,
    project_points,
)
from meva.video.synthetic import SyntheticVideo, SyntheticVideoConfig, film_clip

CONFIG_FILE = Path(__file__).resolve().parents[2] / "conf" / "video" / "synthetic.yaml"


@pytest.fixture(scope="module")
def body() -> BodyModel:
    return BodyModel.builtin()


def _config(**changes) -> SyntheticVideoConfig:
    """The shipped config with tiny sizes (and ``changes`` as dotted-key overrides)."""
    cfg = OmegaConf.load(CONFIG_FILE)
    cfg.feature_dim = 32
    cfg.backbone.hidden_dim = 64
    for split in cfg.splits.values():
        for spec in split.values():
            spec.sequences, spec.frames = 2, 60
    for key, value in changes.items():
        OmegaConf.update(cfg, key, value)
    return SyntheticVideoConfig.from_cfg(cfg)


def _clips(split: str) -> list:
    base = {"train": 0, "val": 100, "test": 200}[split]
    return [toy_clip(T=80, seed=base + i, subject=f"{split}{i}", name=f"c{i}") for i in range(3)]


def _film(body, config, kind="3d", flavour="wild", seed=0, clip=None):
    clip = clip or toy_clip(T=90, seed=3)
    betas = synthetic.subject_betas(clip.subject, 0, 1.0)
    return film_clip(
        clip,
        0,
        clip.num_frames,
        betas,
        config.flavours[flavour],
        kind,
        body,
        config.make_backbone(),
        config.bbox_scale,
        np.random.default_rng(seed),
    )


def test_labels_are_consistent_camera_frame_quantities(body):
    config = _config()
    out = _film(body, config)
    T = out["features"].shape[0]
    pose = torch.from_numpy(out["pose"].reshape(T, 24, 3))
    betas, trans = torch.from_numpy(out["betas"]), torch.from_numpy(out["trans"])
    np.testing.assert_allclose(
        body.common14(pose, betas, trans).numpy(), out["joints3d"], atol=1e-5
    )
    np.testing.assert_allclose(
        body.joints(pose, betas, trans).numpy(), out["joints3d_smpl24"], atol=1e-5
    )
    cam = config.flavours["wild"].camera
    pixels = project_points(out["joints3d"], CameraIntrinsics(cam.focal_px, *cam.image_size))
    bbox = bbox_from_keypoints(pixels, scale=1.2)
    np.testing.assert_allclose(out["bbox"], bbox, rtol=1e-4)
    np.testing.assert_allclose(out["kp2d"][..., :2], normalize_to_crop(pixels, bbox), atol=1e-4)
    assert np.abs(out["kp2d"][..., :2]).max() <= 1 / 1.2 + 1e-5
    assert np.all(out["kp2d"][..., 2] == 1.0)
    # OpenCV camera, +Y down: an upright body's up axis points towards camera −Y.
    up = aa_to_rotmat(pose[:, 0].double())[:, :, 1].numpy()
    assert up[:, 1].mean() < -0.5
    # The crop keypoints are (nearly) a weak-perspective view of the camera-frame joints.
    rel = out["joints3d"] - out["joints3d"][:, 2:4].mean(axis=1, keepdims=True)
    cam_fit = fit_weak_perspective(rel, out["kp2d"][..., :2])
    s, t = cam_fit[:, :1, None], cam_fit[:, None, 1:]
    residual = np.abs(s * (rel[..., :2] + t) - out["kp2d"][..., :2])
    assert residual.mean() < 0.02 and residual.max() < 0.15  # perspective: depth spread ~±10 %


def test_occlusion_corrupts_only_occluded_frames_and_2d_labels_drop_them(body):
    strong = _config(**{"flavours.wild.occlusion.rate": [0.3, 0.4]})
    none = _config(
        **{"flavours.wild.occlusion.rate": [0.3, 0.4], "flavours.wild.occlusion.strength": 0.0}
    )
    a, b = _film(body, strong, seed=5), _film(body, none, seed=5)
    occluded_frames = a["occluded"].any(axis=1)
    assert 0.3 <= occluded_frames.mean() <= 0.4 + 45 / 90
    diff = np.abs(a["features"] - b["features"]).max(axis=1)
    assert np.all(diff[~occluded_frames] == 0) and np.all(diff[occluded_frames] > 0.05)
    two_d = _film(body, strong, kind="2d", seed=5)
    conf = two_d["kp2d"][..., 2]
    assert np.all(conf[two_d["occluded"]] == 0)
    assert np.all((conf[~two_d["occluded"]] >= 0.6) & (conf[~two_d["occluded"]] <= 1))
    assert "joints3d" not in two_d and "pose" not in two_d
    # Same draws → bit-identical; the studio flavour is gentler than the wild one.
    assert np.array_equal(_film(body, strong, seed=5)["features"], a["features"])


def _video(config, body, root, motion_key=None):
    return SyntheticVideo(
        config, body, _clips, root, motion_key or {"name": "toy"}, {"source": "builtin"}
    )


def test_splits_are_deterministic_cached_and_keyed_by_config(body, tmp_path, monkeypatch):
    config = _config()
    first = _video(config, body, tmp_path / "a").split("train")
    again = _video(config, body, tmp_path / "b").split("train")
    assert set(first) == {"wild3d", "studio3d", "wild2d"}
    for name in first:
        for x, y in zip(first[name].sequences, again[name].sequences, strict=True):
            assert x.name == y.name and np.array_equal(x.features, y.features)
    assert isinstance(first["wild3d"].sequences[0].features, np.memmap)
    assert first["wild2d"].sequences[0].joints3d is None and not first["wild2d"].has_3d
    assert np.all(first["studio3d"].sequences[0].w_smpl == 0)
    assert first["wild3d"].stride == 22 and first["studio3d"].stride == 45
    # A second load reads the cache: filming is not called again.
    monkeypatch.setattr(synthetic, "film_clip", lambda *a, **k: pytest.fail("regenerated"))
    cached = _video(config, body, tmp_path / "a").split("train")
    assert np.array_equal(
        cached["wild3d"].sequences[1].features, first["wild3d"].sequences[1].features
    )
    monkeypatch.undo()
    video = _video(config, body, tmp_path / "a")
    assert video.cache_key("train") != video.cache_key("test")
    assert video.cache_key("train") != _video(_config(seed=1), body, tmp_path).cache_key("train")
    noisier = _config(**{"flavours.wild.noise.feature": 0.2})
    assert video.cache_key("train") != _video(noisier, body, tmp_path).cache_key("train")
    assert video.cache_key("train") != _video(config, body, tmp_path, {"name": "x"}).cache_key(
        "train"
    )
    other = _video(_config(seed=1), body, tmp_path / "c").split("train")
    assert not np.array_equal(
        other["wild3d"].sequences[0].features, first["wild3d"].sequences[0].features
    )


def test_config_rejects_unknown_keys_and_flavours():
    cfg = OmegaConf.load(CONFIG_FILE)
    cfg.flavours.wild.noise.jitter = 0.1
    with pytest.raises(TypeError, match="jitter"):
        SyntheticVideoConfig.from_cfg(cfg)
    cfg = OmegaConf.load(CONFIG_FILE)
    cfg.splits.train.wild3d.flavour = "lunar"
    with pytest.raises(ValueError, match="lunar"):
        SyntheticVideoConfig.from_cfg(cfg)
    with pytest.raises(ValueError, match="2d dataset has no SMPL"):
        dataclasses.replace(
            SyntheticVideoConfig.from_cfg(OmegaConf.load(CONFIG_FILE)).splits["train"]["wild2d"],
            w_3d=1.0,
        )


def test_subjects_are_disjoint_across_splits_of_the_motion_corpus(body, tmp_path):
    from meva.motion.corpus import load_corpus

    motion = {
        "name": "synthetic",
        "seed": 7,
        "subjects_per_split": {"train": 2, "val": 1, "test": 1},
        "clips_per_subject": 1,
        "seconds": 3.0,
    }
    config = _config()
    video = SyntheticVideo(config, body, lambda s: load_corpus(motion, s), tmp_path, motion, {})
    subjects, shapes = {}, {}
    for split in ("train", "val", "test"):
        seqs = [s for part in video.split(split).values() for s in part.sequences]
        subjects[split] = {s.subject for s in seqs}
        shapes[split] = {tuple(np.round(s.betas[0], 5)) for s in seqs if s.betas is not None}
    assert subjects["train"] and subjects["val"] and subjects["test"]
    assert not subjects["train"] & subjects["val"] and not subjects["train"] & subjects["test"]
    assert not subjects["val"] & subjects["test"]
    assert not shapes["train"] & shapes["test"] and not shapes["val"] & shapes["test"]


DATA = Path(__file__).resolve().parents[2] / ".." / "shared" / "data"


@pytest.mark.data
def test_real_cmu_mocap_clip_films_with_consistent_labels(body):
    path = DATA / "cmu_mocap" / "train" / "02_01.bvh"
    if not path.is_file():
        pytest.skip(f"real data not found: {path} (../shared/data is absent in a fresh clone)")
    from meva.motion.retarget import load_bvh

    clip = load_bvh(path)
    config = _config()
    frames = min(clip.num_frames, 120)
    out = film_clip(
        clip,
        0,
        frames,
        synthetic.subject_betas(clip.subject, 0, 1.0),
        config.flavours["wild"],
        "3d",
        body,
        config.make_backbone(),
        config.bbox_scale,
        np.random.default_rng(0),
    )
    pose = torch.from_numpy(out["pose"].reshape(frames, 24, 3))
    joints = body.common14(pose, torch.from_numpy(out["betas"]), torch.from_numpy(out["trans"]))
    np.testing.assert_allclose(joints.numpy(), out["joints3d"], atol=1e-5)
    assert out["joints3d"][..., 2].min() > 1.0  # the walking subject never nears the lens
    assert np.isfinite(out["features"]).all()
