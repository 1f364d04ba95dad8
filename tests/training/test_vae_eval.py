"""Reconstruction evaluation: camera-like root, static oracle, PCA reference, metrics."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from scipy.spatial.transform import Rotation

from meva.geometry.body import BodyModel
from meva.geometry.rotations import aa_to_rot6d, rot6d_to_rotmat
from meva.motion.clip import MotionClip
from meva.training.vae_eval import (
    PCAReference,
    evaluate_reconstruction,
    held_out_windows,
    pose_and_motion_error,
    reorient_root,
    static_oracle,
    window_metrics,
)


def _clip(frames: int, seed: int = 0) -> MotionClip:
    rng = np.random.default_rng(seed)
    t = np.arange(frames)[:, None, None] / 30.0
    amp, freq, phase = rng.uniform(0.1, 0.5, (3, 1, 24, 3))
    poses = amp * np.sin(2 * np.pi * freq * 2 * t + 6 * phase)
    trans = np.zeros((frames, 3))
    trans[:, 2] = np.linspace(0, 1, frames)
    return MotionClip(poses=poses, trans=trans, fps=30.0, source="test", subject=f"s{seed}",
                      name=f"c{seed}")  # fmt: skip


def test_reorient_root_sets_frame0_and_keeps_relative_motion() -> None:
    gen = torch.Generator().manual_seed(0)
    aa = 0.5 * torch.randn(3, 8, 24, 3, generator=gen, dtype=torch.float64)
    rot6d = aa_to_rot6d(aa).reshape(3, 8, 144)
    targets = torch.as_tensor(Rotation.random(3, random_state=1).as_matrix())
    out = reorient_root(rot6d, targets)
    root, new_root = rot6d_to_rotmat(rot6d[..., :6]), rot6d_to_rotmat(out[..., :6])
    torch.testing.assert_close(new_root[:, 0], targets)
    rel = root[:, :1].transpose(-1, -2) @ root
    new_rel = new_root[:, :1].transpose(-1, -2) @ new_root
    torch.testing.assert_close(new_rel, rel)
    torch.testing.assert_close(out[..., 6:], rot6d[..., 6:])  # body joints untouched


def test_static_oracle_is_the_chordal_mean_rotation() -> None:
    # A joint swinging symmetrically about one axis, -θ..θ: its chordal mean is the identity.
    angles = torch.linspace(-0.8, 0.8, 9, dtype=torch.float64)
    aa = torch.zeros(1, 9, 24, 3, dtype=torch.float64)
    aa[0, :, 5, 0] = angles
    aa[0, :, 0] = torch.tensor([0.3, -0.2, 0.1], dtype=torch.float64)  # constant root
    out = static_oracle(aa_to_rot6d(aa).reshape(1, 9, 144)).reshape(1, 9, 24, 6)
    mats = rot6d_to_rotmat(out)
    torch.testing.assert_close(mats[0, :, 5], torch.eye(3, dtype=torch.float64).expand(9, 3, 3))
    expected_root = torch.as_tensor(Rotation.from_rotvec([0.3, -0.2, 0.1]).as_matrix())
    torch.testing.assert_close(mats[0, :, 0], expected_root.expand(9, 3, 3))
    # Not the same as averaging the 6D numbers (whose Gram-Schmidt would give a shorter
    # rotation only by luck): an asymmetric swing gives the SVD projection of the mean matrix.
    aa[0, :, 5, 0] = torch.linspace(0.0, 1.2, 9, dtype=torch.float64)
    mats = rot6d_to_rotmat(static_oracle(aa_to_rot6d(aa).reshape(1, 9, 144)).reshape(1, 9, 24, 6))
    mean = rot6d_to_rotmat(aa_to_rot6d(aa[0, :, 5])).mean(0)
    u, _, vh = torch.linalg.svd(mean)
    torch.testing.assert_close(mats[0, 0, 5], u @ vh)


def test_pca_is_exact_on_a_low_rank_corpus_and_lossy_below_its_rank() -> None:
    gen = torch.Generator().manual_seed(0)
    basis = torch.randn(4, 5 * 144, generator=gen, dtype=torch.float64)
    codes = torch.randn(200, 4, generator=gen, dtype=torch.float64)
    windows = (0.3 + codes @ basis).reshape(200, 5, 144)
    held = (0.3 + torch.randn(7, 4, generator=gen, dtype=torch.float64) @ basis).reshape(7, 5, 144)
    exact = PCAReference(windows, dim=4)
    torch.testing.assert_close(exact.reconstruct(held), held)
    assert exact.explained == pytest.approx(1.0)
    lossy = PCAReference(windows, dim=2)
    assert (lossy.reconstruct(held) - held).abs().max() > 0.1
    with pytest.raises(ValueError, match="code size"):
        PCAReference(windows[:3], dim=4)


def test_held_out_windows_cut_whole_windows_and_reject_short_clips() -> None:
    clips = [_clip(25, 0), _clip(10, 1), _clip(12, 2)]
    held = held_out_windows(clips, window=10, split="val", seed=0)
    assert held.rot6d.shape == (2 + 1 + 1, 10, 144)
    again = held_out_windows(clips, window=10, split="val", seed=0)
    torch.testing.assert_close(held.rot6d, again.rot6d)  # seeded
    other = held_out_windows(clips, window=10, split="test", seed=0)
    assert (other.rot6d[:, 0, :6] - held.rot6d[:, 0, :6]).abs().max() > 0.1
    with pytest.raises(ValueError, match="no clip is as long as the window W = 30"):
        held_out_windows(clips, window=30, split="test")


def test_metrics_are_zero_for_a_perfect_reconstruction_and_positive_for_the_oracle() -> None:
    body = BodyModel.builtin()
    held = held_out_windows([_clip(40, 3)], window=20, split="test", seed=1)

    class Echo(torch.nn.Module):  # a "VAE" that returns its input
        latent_dim, initial_frame = 4, "predicted"

        def forward(self, x):
            from meva.models.vae import VAEOutput

            z = torch.zeros(x.shape[0], 4)
            return VAEOutput(recon=x, mu=z, logvar=z, z=z)

    echo = Echo()
    echo.register_parameter("p", torch.nn.Parameter(torch.zeros(1)))
    res = evaluate_reconstruction(echo, body, [held], pca=None)["test"]
    assert res["vae"]["mpjpe"] == pytest.approx(0.0, abs=1e-3)  # float32 model, in mm
    assert res["vae"]["accel_error"] == pytest.approx(0.0, abs=1e-3)
    assert res["vae"]["accel"] == pytest.approx(res["ground_truth"]["accel"], rel=1e-4)
    assert res["static_oracle"]["mpjpe"] > 10.0  # the clip swings joints by ±0.5 rad
    assert res["static_oracle"]["accel"] == pytest.approx(0.0, abs=1e-3)  # no motion at all
    assert res["vae"]["pose_error"] == pytest.approx(0.0, abs=1e-3)
    assert res["vae"]["motion_error"] == pytest.approx(0.0, abs=1e-3)
    # A held pose misses exactly the ground truth's motion about its mean.
    assert res["ground_truth"]["motion"] > 10.0
    assert res["static_oracle"]["motion_error"] == pytest.approx(res["ground_truth"]["motion"],
                                                                 rel=1e-6)  # fmt: skip
    assert res["windows"] == 2 and res["frames"] == 40


def test_window_metrics_average_per_window_values() -> None:
    gen = torch.Generator().manual_seed(2)
    gt = torch.randn(3, 6, 14, 3, generator=gen, dtype=torch.float64) * 0.1
    pred = gt.clone()
    pred[1] += torch.tensor([0.0, 0.0, 0.03], dtype=torch.float64) * torch.linspace(
        0, 1, 14, dtype=torch.float64
    ).reshape(14, 1)  # only window 1 is wrong
    m = window_metrics(pred, gt)
    from meva.evaluation.metrics import mpjpe

    assert m["mpjpe"] == pytest.approx(mpjpe(pred[1], gt[1]) / 3)


def test_pose_and_motion_error_separate_a_held_offset_from_a_wrong_motion() -> None:
    gen = torch.Generator().manual_seed(4)
    gt = torch.randn(10, 14, 3, generator=gen, dtype=torch.float64) * 0.1
    offset = gt.clone()
    offset[:, 0, 0] += 0.014  # joint 0 (not a hip: the pelvis alignment keeps it) 14 mm off
    assert pose_and_motion_error(offset, gt) == pytest.approx((1.0, 0.0), abs=1e-9)
    wobble = gt.clone()
    sign = torch.tensor([1.0, -1.0] * 5, dtype=torch.float64)
    wobble[:, 0, 0] += 0.014 * sign  # zero-mean over the window: motion only
    pose, motion = pose_and_motion_error(wobble, gt)
    assert pose == pytest.approx(0.0, abs=1e-9) and motion == pytest.approx(1.0, abs=1e-9)
