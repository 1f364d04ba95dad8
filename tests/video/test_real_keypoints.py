"""video=real_keypoints: its config, bodies and cameras, the detections against the labels under
each error model, the resampling predict does, and a whole split at CI size."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np
import pytest
from hydra import compose, initialize_config_dir
from omegaconf import OmegaConf
from video_fixtures import toy_clip

from ci_config import CONF, ci_cfg
from meva import pipeline
from meva.geometry.body import build_body_model
from meva.plain_config import plain
from meva.video.detector_errors import REAL_DETECTOR
from meva.video.predict_input import PredictInput, resample
from meva.video.real_keypoints import (
    RealKeypointConfig,
    film_real_sequence,
    real_keypoint_split,
    resample_detections,
    sample_betas,
    sample_intrinsics,
)
from meva.video.sources import video_split


def _cfg(*overrides: str, root: Path = Path("unused"), run: tuple[str, ...] = ()):
    """experiment=ci (its small synthetic motion) with video=real_keypoints's own file (the CI
    experiment's video.splits name the benchmark's datasets); ``run``: root overrides."""
    cfg = ci_cfg(root, "video", *run)
    video = OmegaConf.merge(OmegaConf.load(CONF / "video" / "real_keypoints.yaml"),
                            OmegaConf.from_dotlist(list(overrides)))  # fmt: skip
    OmegaConf.set_struct(cfg, False)
    cfg.video = video
    return cfg


def _config(**changes) -> RealKeypointConfig:
    return dataclasses.replace(RealKeypointConfig.from_cfg(plain(_cfg().video)), **changes)


def test_the_config_reads_and_refuses_bad_values_naming_the_key() -> None:
    config = _config()
    assert config.errors == "real" and config.offsets and config.fps == 30.0
    assert config.source_fps == (25.0, 30.0, 50.0, 60.0) and config.splits["train"]["real3d"]
    video = OmegaConf.to_container(_cfg().video)
    for key, value, words in (("detector.errors", "perfect", "detector.errors"),
                              ("camera.focal_fraction", [1.2, 0.6], "camera.focal_fraction"),
                              ("camera.portrait", 1.5, "camera.portrait"),
                              ("camera.source_fps", [], "camera.source_fps")):  # fmt: skip
        bad = OmegaConf.create(video)
        OmegaConf.update(bad, key, value)
        with pytest.raises(ValueError, match=words.replace(".", r"\.")):
            RealKeypointConfig.from_cfg(plain(bad))


def test_bodies_and_cameras_cover_the_stated_ranges() -> None:
    config = _config()
    rng = np.random.default_rng(0)
    betas = np.stack([sample_betas(rng, config) for _ in range(4000)])
    assert np.abs(betas).max() <= config.betas_clip
    assert betas.std() == pytest.approx(0.960, abs=0.02)  # N(0, 1) clipped at ±2: std 0.960
    cameras = [sample_intrinsics(rng, config) for _ in range(4000)]
    portrait = np.mean([c.height > c.width for c in cameras])
    assert portrait == pytest.approx(config.portrait, abs=0.03)
    fraction = np.array([c.focal_px / max(c.width, c.height) for c in cameras])
    assert fraction.min() >= 0.6 and fraction.max() <= 1.4
    assert {max(c.width, c.height) for c in cameras} == {1280, 1920}
    assert {min(c.width, c.height) for c in cameras} == {720, 1080}


def test_detections_are_resampled_as_predict_resamples_a_real_video() -> None:
    rng = np.random.default_rng(1)
    kp = np.concatenate([rng.uniform(0, 500, (50, 14, 2)), rng.uniform(0, 1, (50, 14, 1))], -1)
    kp[rng.random((50, 14)) < 0.1, 2] = 0.0
    boxes = rng.uniform(100, 400, (50, 4))
    inp = PredictInput("x", "x", None, kp, boxes, np.arange(50), 60.0, True, np.zeros(50, bool))
    theirs, positions = resample(inp, 30.0)
    ours, our_boxes = resample_detections(kp, boxes, positions)
    assert np.array_equal(ours, theirs.keypoints) and np.array_equal(our_boxes, theirs.bboxes)


def _film(config: RealKeypointConfig, fps: float, seed: int, frames: int = 90) -> dict:
    clip = toy_clip(T=150, seed=seed)
    body = build_body_model("builtin")
    betas = sample_betas(np.random.default_rng(seed), config)
    return film_real_sequence(clip, 10, frames, betas, body, config, np.random.default_rng(seed),
                              fps)  # fmt: skip


def test_exact_detections_are_the_labels_at_every_source_rate() -> None:
    config = _config(errors="none", offsets=False)
    for fps in (25.0, 30.0, 60.0):
        out = _film(config, fps, seed=2)
        features = out["features"].reshape(-1, 14, 3)
        assert len(features) == len(out["joints3d"]) == len(out["pose"])
        assert len(features) == (89 if fps == 25 else 90)  # 89/30 s is 74.2 frames at 25 fps
        assert np.allclose(features[..., :2], out["kp2d"][..., :2], atol=1e-5)
        assert (features[..., 2] == 1).all() and (out["kp2d"][..., 2] == 1).all()
        assert np.abs(out["kp2d"][..., :2]).max() <= 1.0  # inside the detections' crop


def test_real_errors_against_the_labels_match_the_error_model() -> None:
    config = _config(offsets=False)
    gaps, dropped = [], []
    for seed in range(40):
        out = _film(config, 30.0, seed=seed)
        features = out["features"].reshape(-1, 14, 3)
        seen = features[..., 2] > 0
        gaps.append(((features[..., :2] - out["kp2d"][..., :2]) / 2)[seen])  # box sides
        dropped.append(~seen)
    gap = np.concatenate(gaps).reshape(-1)
    per_axis = 1.4826 * np.median(np.abs(gap - np.median(gap)))  # robust: a swap is an outlier
    spread = np.asarray(REAL_DETECTOR.spread)
    want = np.sqrt(REAL_DETECTOR.bias**2 + np.mean(spread**2) + REAL_DETECTOR.white**2)
    assert per_axis == pytest.approx(want, rel=0.2), (per_axis, want)
    share = np.concatenate(dropped).mean()
    assert share == pytest.approx(REAL_DETECTOR.dropout_fraction, abs=0.03)


def test_the_benchmark_detector_is_the_benchmarks_white_noise() -> None:
    out = _film(_config(errors="benchmark", offsets=False), 30.0, seed=3)
    features = out["features"].reshape(-1, 14, 3)
    gap = features[..., :2] - out["kp2d"][..., :2]
    assert gap.std() == pytest.approx(0.02, rel=0.2)  # crop units (the box is the detections')
    assert features[..., 2].min() >= 0.6 and features[..., 2].max() <= 1.0


def test_a_split_at_ci_size_through_the_video_source(tmp_path: Path) -> None:
    cfg = _cfg("splits.train.real3d.sequences=3", "splits.train.real3d.frames=40",
               root=tmp_path)  # fmt: skip
    parts = video_split(cfg, "train")
    (part,) = parts.values()
    assert part.name == "real3d" and part.has_3d and len(part.sequences) == 3
    assert {s.features.shape[1] for s in part.sequences} == {42}
    again = real_keypoint_split(cfg, "train")["real3d"]
    pairs = zip(part.sequences, again.sequences, strict=True)
    assert all(np.array_equal(a.features, b.features) for a, b in pairs)


def test_the_preset_composes_real_motion_and_this_source() -> None:
    with initialize_config_dir(str(CONF), version_base="1.3"):
        cfg = compose("config", overrides=["experiment=keypoints_real"])
    assert cfg.video.name == "real_keypoints" and cfg.video.features == "keypoints"
    assert cfg.motion.name == "mix" and cfg.model.name == "meva"
    assert cfg.model.training.epochs == 7  # the quickstart's budget


def test_a_keypoint_vibe_trains_and_evaluates_on_it_at_ci_size(tmp_path: Path) -> None:
    sizes = [f"splits.{split}.{name}.{key}={value}"
             for split, name in (("train", "real3d"), ("val", "real"), ("test", "real"))
             for key, value in (("sequences", 2), ("frames", 40))]  # fmt: skip
    cfg = _cfg(*sizes, root=tmp_path, run=("+ablation=vibe", "stage=all"))
    pipeline.run(cfg)
    (folder,) = (tmp_path / "runs" / "eval").glob("eval-*/")
    metrics = json.loads((folder / "metrics.json").read_text())
    assert set(metrics["test"]) == {"real"} and metrics["model"] == "vibe"
    assert metrics["counts"]["real"]["n_sequences"] == 2
