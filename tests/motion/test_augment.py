"""The VAE augmentations: LR mirror, RR random root, FR speed change, time reversal, presets."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import torch
from omegaconf import OmegaConf
from scipy.spatial.transform import Rotation

from meva.geometry.body import BodyModel
from meva.geometry.joints import SMPL24_MIRROR
from meva.motion.augment import (
    AugmentConfig,
    augment_corpus,
    change_rate,
    mirror,
    random_root,
    sample_root_rotation,
    time_reverse,
)
from meva.motion.clip import MotionClip
from meva.motion.retarget import builtin_target, load_bvh

ROOT = Path(__file__).resolve().parents[2]
WALK = ROOT / ".." / "shared" / "data" / "cmu_mocap" / "train" / "02_01.bvh"
PRESETS = ("full", "none", "rr", "fr_lr")


def _clip(frames: int = 61, fps: float = 60.0, seed: int = 0) -> MotionClip:
    rng = np.random.default_rng(seed)
    t = np.arange(frames)[:, None, None] / fps
    freq, phase = rng.uniform(0.2, 1.5, (1, 24, 3)), rng.uniform(0, 6, (1, 24, 3))
    poses = 0.6 * np.sin(2 * np.pi * freq * t + phase)
    trans = np.cumsum(rng.normal(scale=0.01, size=(frames, 3)), axis=0) + np.array([0, 0.9, 0])
    return MotionClip(poses, trans, fps, "test", "7", f"clip{seed}")


def _snapshot(clip: MotionClip) -> tuple[np.ndarray, np.ndarray]:
    return clip.poses.copy(), clip.trans.copy()


def _unchanged(clip: MotionClip, snap: tuple[np.ndarray, np.ndarray]) -> bool:
    return np.array_equal(clip.poses, snap[0]) and np.array_equal(clip.trans, snap[1])


def _rotations(aa: np.ndarray) -> Rotation:
    return Rotation.from_rotvec(np.asarray(aa, dtype=np.float64).reshape(-1, 3))


def test_mirror_twice_is_the_original_and_mirrors_joints_through_x0() -> None:
    clip = _clip()
    snap = _snapshot(clip)
    once = mirror(clip)
    twice = mirror(once)
    assert _unchanged(clip, snap)
    np.testing.assert_allclose(twice.poses, clip.poses, atol=1e-7)
    np.testing.assert_allclose(twice.trans, clip.trans, atol=1e-7)
    np.testing.assert_array_equal(mirror(clip, mirror_trans=False).trans, clip.trans)
    # Posed joints of the mirror = the mirror image of the posed joints (x → −x, sides swapped).
    body = BodyModel.builtin().double()

    def posed(c: MotionClip) -> np.ndarray:
        with torch.no_grad():
            pose = torch.as_tensor(c.poses, dtype=torch.float64)
            return body.joints(pose, transl=torch.as_tensor(c.trans, dtype=torch.float64)).numpy()

    j, m = posed(clip), posed(once)

    expected = j[:, list(SMPL24_MIRROR)] * np.array([-1.0, 1.0, 1.0])
    np.testing.assert_allclose(m, expected, atol=1e-5)


@pytest.mark.skipif(not WALK.is_file(), reason="../shared/data/cmu_mocap is absent")
def test_the_mirror_of_a_real_walk_swaps_the_leading_foot() -> None:
    walk = load_bvh(WALK, target=builtin_target())
    mirrored = mirror(walk)
    body = BodyModel.builtin()

    def ankle_forward_speed(clip: MotionClip) -> np.ndarray:
        with torch.no_grad():
            joints = body.joints(torch.as_tensor(clip.poses), transl=torch.as_tensor(clip.trans))
        joints = joints.numpy().astype(np.float64)
        heading = joints[-1, 0, [0, 2]] - joints[0, 0, [0, 2]]
        heading /= np.linalg.norm(heading)
        velocity = np.diff(joints[:, [7, 8]][..., [0, 2]], axis=0) * clip.fps  # (T-1, 2, 2)
        return velocity @ heading  # (T-1, 2): left, right ankle speed along the walk

    orig, mirr = ankle_forward_speed(walk), ankle_forward_speed(mirrored)
    corr = lambda a, b: float(np.corrcoef(a, b)[0, 1])  # noqa: E731
    # The mirrored left foot moves as the original right foot did, and vice versa; in the
    # original the two feet are out of phase.
    assert corr(mirr[:, 0], orig[:, 1]) > 0.95 and corr(mirr[:, 1], orig[:, 0]) > 0.95
    assert corr(orig[:, 0], orig[:, 1]) < 0.0

    def leading_foot(speed: np.ndarray) -> int:
        moving = speed > 0.5 * speed.max()  # swing phase: the foot travels forward fast
        return int(np.argmin([np.argmax(moving[:, 0]), np.argmax(moving[:, 1])]))

    assert leading_foot(mirr) == 1 - leading_foot(orig)


def test_random_root_keeps_every_frame_relative_to_frame_0() -> None:
    clip = _clip()
    snap = _snapshot(clip)
    rng = np.random.default_rng(5)
    for mode in ("hemisphere", "sphere"):
        out = random_root(clip, rng, mode)
        assert _unchanged(clip, snap)
        before, after = _rotations(clip.poses[:, 0]), _rotations(out.poses[:, 0])
        rel_before = (before[0].inv() * before).as_matrix()
        rel_after = (after[0].inv() * after).as_matrix()
        np.testing.assert_allclose(rel_after, rel_before, atol=1e-5)
        np.testing.assert_array_equal(out.poses[:, 1:], clip.poses[:, 1:])
        np.testing.assert_array_equal(out.trans, clip.trans)
    target = Rotation.from_euler("XY", [3.5, 1.0]).as_matrix()
    out = random_root(clip, target=target)
    np.testing.assert_allclose(_rotations(out.poses[0, 0]).as_matrix()[0], target, atol=1e-6)
    # rotate_trans turns the trajectory with the root about the frame-0 pelvis.
    turned = random_root(clip, target=target, rotate_trans=True)
    change = Rotation.from_matrix(target) * _rotations(clip.poses[0, 0])[0].inv()
    moved = change.apply(clip.trans - clip.trans[0])
    np.testing.assert_allclose(turned.trans - turned.trans[0], moved, atol=1e-5)


def test_hemisphere_draw_is_rx_pitch_times_ry_yaw_in_the_original_ranges() -> None:
    rng, replay = np.random.default_rng(11), np.random.default_rng(11)
    for _ in range(50):
        drawn = sample_root_rotation(rng, "hemisphere")
        yaw, pitch = replay.uniform(0, 2 * np.pi), replay.uniform(np.pi, 4 * np.pi / 3)
        cy, sy, cp, sp = np.cos(yaw), np.sin(yaw), np.cos(pitch), np.sin(pitch)
        rx = np.array([[1, 0, 0], [0, cp, -sp], [0, sp, cp]])
        ry = np.array([[cy, 0, sy], [0, 1, 0], [-sy, 0, cy]])
        np.testing.assert_allclose(drawn, rx @ ry, atol=1e-12)
    # The body's up axis (+y) ends up pointing 180°–240° away from +y: upside down, tilted.
    ups = np.stack([sample_root_rotation(rng, "hemisphere")[:, 1] for _ in range(500)])
    tilt = np.degrees(np.arccos(np.clip(ups[:, 1], -1, 1)))
    assert tilt.min() >= 120.0 - 1e-9 and tilt.max() <= 180.0


def test_sphere_draw_is_uniform_over_rotations() -> None:
    rng = np.random.default_rng(2)
    mats = np.stack([sample_root_rotation(rng, "sphere") for _ in range(4000)])
    # Haar measure: E[R] = 0, and every column (e.g. the body's up axis) is uniform on the
    # sphere: mean 0, E[x²] = E[y²] = E[z²] = 1/3.
    assert np.abs(mats.mean(axis=0)).max() < 0.05
    up = mats[:, :, 1]
    assert np.abs(up.mean(axis=0)).max() < 0.05
    np.testing.assert_allclose((up**2).mean(axis=0), 1 / 3, atol=0.03)


def test_speed_change_60_to_30_halves_the_length_both_ways() -> None:
    clip = _clip(frames=120, fps=60.0)
    snap = _snapshot(clip)
    strided = change_rate(clip, 30.0, "stride")
    interp = change_rate(clip, 30.0, "interpolate")
    assert _unchanged(clip, snap)
    assert strided.num_frames == 60 and strided.fps == 30.0
    assert interp.num_frames == 60 and interp.fps == 30.0
    np.testing.assert_array_equal(strided.poses, clip.poses[::2])
    np.testing.assert_allclose(interp.poses, clip.poses[::2], atol=1e-6)
    up = change_rate(_clip(frames=31, fps=30.0), 40.0, "interpolate")
    assert up.num_frames == 41 and up.fps == 40.0
    with pytest.raises(ValueError, match=r"stride.*motion\.fps=null"):
        change_rate(_clip(fps=30.0), 40.0, "stride")


def test_stride_rates_follow_the_original_table() -> None:
    """MEVA §2.2: 120 fps → strides 6, 4, 3; 60 fps → 3, 2, 1; duplicates dropped."""
    cfg = AugmentConfig(rates=[20, 30, 40], rate_method="stride")
    table = {120.0: [20.0, 30.0, 40.0], 60.0: [20.0, 30.0, 60.0], 100.0: [20.0, 100 / 3, 50.0]}
    for fps, want in table.items():
        out = augment_corpus([_clip(frames=240, fps=fps)], cfg)
        np.testing.assert_allclose(sorted(c.fps for c in out), want)
    same = augment_corpus([_clip(frames=240, fps=45.0)], cfg)  # strides 2, 1, 1
    assert sorted(c.fps for c in same) == [22.5, 45.0]


def test_time_reverse_twice_is_the_original() -> None:
    clip = _clip()
    back = time_reverse(clip)
    np.testing.assert_array_equal(back.poses, clip.poses[::-1])
    np.testing.assert_array_equal(time_reverse(back).poses, clip.poses)


@pytest.mark.parametrize("preset", PRESETS)
def test_presets_build_and_expand_as_the_original(preset: str) -> None:
    cfg = AugmentConfig.from_cfg(OmegaConf.load(ROOT / "conf" / "augment" / f"{preset}.yaml"))
    assert cfg.name == preset
    clips = [_clip(frames=90, fps=30.0, seed=s) for s in range(2)]
    snaps = [_snapshot(c) for c in clips]
    out = augment_corpus(clips, cfg, seed=3)
    assert all(_unchanged(c, s) for c, s in zip(clips, snaps, strict=True))
    per_clip = {"full": 18, "none": 1, "rr": 3, "fr_lr": 6}[preset]
    assert len(out) == 2 * per_clip
    assert cfg.time_reverse_prob == (0.5 if preset == "full" else 0.0)
    again = augment_corpus(clips, cfg, seed=3)
    assert all(np.array_equal(a.poses, b.poses) for a, b in zip(out, again, strict=True))
    if cfg.root_draws:
        other = augment_corpus(clips, cfg, seed=4)
        assert not np.allclose(out[0].poses[:, 0], other[0].poses[:, 0])
        roots = _rotations(np.stack([c.poses[0, 0] for c in out]))
        assert len({tuple(np.round(r, 6)) for r in roots.as_rotvec()}) == len(out)


def test_augment_config_rejects_typos_and_bad_values() -> None:
    with pytest.raises(TypeError, match="root_drawz"):
        AugmentConfig.from_cfg({"root_drawz": 3})
    with pytest.raises(ValueError, match="rate_method"):
        AugmentConfig(rate_method="cubic")
    with pytest.raises(ValueError, match="rates"):
        AugmentConfig(rates=[30, -1])
    with pytest.raises(ValueError, match="joint_offset_deg"):
        AugmentConfig(joint_offset_deg=-5)
