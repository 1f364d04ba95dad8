"""The temporally correlated evidence noise (issue #15, point 1): its statistics, its seeding, and
that a zero amplitude leaves the simulated benchmark bit-identical."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from omegaconf import OmegaConf
from video_fixtures import toy_clip

from meva.geometry.body import BodyModel
from meva.video import synthetic
from meva.video.noise import ar1_coefficient, correlated_noise
from meva.video.synthetic import SyntheticVideoConfig, film_clip
from meva.video.synthetic_config import CorrelatedNoise, NoiseLevels

CONFIG_FILE = Path(__file__).resolve().parents[2] / "conf" / "video" / "synthetic.yaml"


def _autocorrelation(x: np.ndarray, lag: int) -> float:
    """Sample lag-``lag`` autocorrelation pooled over every element, time along axis 0."""
    x = x - x.mean(axis=0)
    return float((x[:-lag] * x[lag:]).mean() / (x * x).mean())


@pytest.mark.parametrize(("amplitude", "frames"), [(0.3, 5.0), (0.05, 20.0)])
def test_variance_and_lag_k_autocorrelation_match_the_configuration(amplitude, frames):
    x = correlated_noise(np.random.default_rng(7), (20000, 40), amplitude, frames)
    assert x.var() == pytest.approx(amplitude**2, rel=0.10)
    # Stationary from the first frame: the first frames have the same spread as the rest.
    assert x[:200].std() == pytest.approx(amplitude, rel=0.10)
    for lag in (1, int(frames), 2 * int(frames)):
        expected = np.exp(-lag / frames)
        assert _autocorrelation(x, lag) == pytest.approx(expected, rel=0.10), lag
    # White noise would have lag-1 autocorrelation 0; τ = 5 gives 0.819, τ = 20 0.951.
    assert _autocorrelation(x, 1) > 0.8


def test_the_draw_is_deterministic_per_seed_and_uses_prod_shape_normals():
    a = correlated_noise(np.random.default_rng(3), (50, 4), 0.1, 10.0)
    b = correlated_noise(np.random.default_rng(3), (50, 4), 0.1, 10.0)
    c = correlated_noise(np.random.default_rng(4), (50, 4), 0.1, 10.0)
    np.testing.assert_array_equal(a, b)
    assert not np.allclose(a, c)
    rng = np.random.default_rng(3)
    correlated_noise(rng, (50, 4), 0.1, 10.0)
    after = np.random.default_rng(3)
    after.standard_normal((50, 4))
    assert rng.standard_normal() == after.standard_normal()
    assert ar1_coefficient(10.0) == pytest.approx(np.exp(-0.1))


def test_config_keys_are_validated_with_their_names():
    white = {"pose": 0.1, "keypoints": 0.02, "feature": 0.1, "detector": 0.02}
    ok = {c: {"amplitude": 0.0, "frames": 15} for c in ("pose", "keypoints", "feature")}
    levels = NoiseLevels(**white, correlated=ok)
    assert levels.correlated["feature"] == CorrelatedNoise(0.0, 15)
    with pytest.raises(ValueError, match=r"noise\.correlated\.pose\.frames: expected a corr"):
        NoiseLevels(**white, correlated={**ok, "pose": {"amplitude": 0.1, "frames": 0}})
    with pytest.raises(ValueError, match=r"noise\.correlated\.feature\.amplitude: expected a std"):
        NoiseLevels(**white, correlated={**ok, "feature": {"amplitude": -1.0, "frames": 5}})
    with pytest.raises(
        ValueError, match=r"noise\.correlated\.keypoints: unknown key\(s\) \['tau'\]"
    ):
        NoiseLevels(**white, correlated={**ok, "keypoints": {"amplitude": 0.0, "tau": 5}})
    with pytest.raises(ValueError, match=r"noise\.correlated: expected the keys"):
        NoiseLevels(**white, correlated={"pose": ok["pose"]})


def _config(**changes) -> SyntheticVideoConfig:
    """The shipped benchmark at a small width (its feature noise as written: no width
    scaling), its correlated parts switched off, then ``changes``: each test switches on only
    what it measures."""
    cfg = OmegaConf.load(CONFIG_FILE)
    cfg.feature_dim, cfg.backbone.hidden_dim = 32, 64
    cfg.noise_reference_dim = cfg.feature_dim
    for flavour in cfg.flavours.values():
        for channel in flavour.noise.correlated.values():
            channel.amplitude = 0.0
    for key, value in changes.items():
        OmegaConf.update(cfg, key, value)
    return SyntheticVideoConfig.from_cfg(cfg)


def _film(config: SyntheticVideoConfig, seed: int = 0) -> dict[str, np.ndarray]:
    clip = toy_clip(T=90, seed=3)
    return film_clip(
        clip, 0, clip.num_frames, synthetic.subject_betas(clip.subject, 0, 1.0),
        config.flavours["wild"], "3d", BodyModel.builtin(), config.make_backbone(),
        config.bbox_scale, np.random.default_rng(seed),
    )  # fmt: skip


def test_zero_amplitude_is_bit_identical_and_non_zero_changes_only_the_features():
    base = _film(_config())
    explicit_zero = _film(_config(**{"flavours.wild.noise.correlated.feature.frames": 3}))
    for key in base:
        np.testing.assert_array_equal(base[key], explicit_zero[key], err_msg=key)
    on = "flavours.wild.noise.correlated"
    for channel in ("pose", "keypoints", "feature"):
        noisy = _film(_config(**{f"{on}.{channel}.amplitude": 0.05}))
        assert np.abs(noisy["features"] - base["features"]).mean() > 1e-3, channel
        # The correlated part has its own stream: occlusion, labels and the box are unchanged.
        for key in ("occluded", "kp2d", "bbox", "joints3d", "pose"):
            np.testing.assert_array_equal(noisy[key], base[key], err_msg=f"{channel}/{key}")
    again = _film(_config(**{f"{on}.feature.amplitude": 0.05}))
    np.testing.assert_array_equal(
        again["features"], _film(_config(**{f"{on}.feature.amplitude": 0.05}))["features"]
    )


def test_feature_channel_adds_exactly_an_ar1_draw_of_the_child_stream():
    amplitude, frames = 0.2, 8.0
    base = _film(_config())
    noisy = _film(_config(**{
        "flavours.wild.noise.correlated.feature.amplitude": amplitude,
        "flavours.wild.noise.correlated.feature.frames": frames,
    }))  # fmt: skip
    added = noisy["features"].astype(np.float64) - base["features"]
    assert added.std() == pytest.approx(amplitude, rel=0.25)
    assert _autocorrelation(added, 1) > 0.7  # white would be ≈ 0


def test_feature_noise_scales_with_the_square_root_of_the_width():
    shipped = OmegaConf.load(CONFIG_FILE)
    wild = shipped.flavours.wild.noise
    assert shipped.noise_reference_dim == 256

    def at(width: int, reference: int = 256) -> SyntheticVideoConfig:
        cfg = OmegaConf.load(CONFIG_FILE)
        cfg.feature_dim, cfg.noise_reference_dim = width, reference
        return SyntheticVideoConfig.from_cfg(cfg)

    same, wide = at(256).flavours["wild"].noise, at(1024).flavours["wild"].noise
    assert same.feature == wild.feature and same.correlated["feature"].amplitude == (
        wild.correlated.feature.amplitude
    )
    assert wide.feature == pytest.approx(2 * wild.feature)  # √(1024 / 256)
    assert wide.correlated["feature"].amplitude == pytest.approx(
        2 * wild.correlated.feature.amplitude
    )
    assert wide.correlated["feature"].frames == wild.correlated.feature.frames
    # Only the feature channel scales: the evidence noise enters before the backbone.
    assert (wide.pose, wide.keypoints, wide.detector) == (wild.pose, wild.keypoints, wild.detector)
    assert wide.correlated["pose"].amplitude == wild.correlated.pose.amplitude
    assert at(64, reference=16).flavours["studio"].noise.feature == pytest.approx(
        2 * shipped.flavours.studio.noise.feature
    )
    for bad in (0, True, 2.5):
        with pytest.raises(ValueError, match=r"video\.noise_reference_dim: expected a feature"):
            at(256, reference=bad)
