"""The exporters on their own: the full-image cameras against the crop camera they re-express,
the BVH writer's round trip through the parser, and the files' schema checks."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import torch

from meva.export.bvh_export import BVH_UNITS_PER_METRE, CAMERA_TO_BVH, smpl_bvh_text
from meva.export.prediction import camera_frame_translation, orig_camera, write_npz
from meva.geometry.body import BodyModel
from meva.geometry.joints import SMPL24_NAMES
from meva.geometry.rotations import aa_to_rotmat
from meva.models.projection import camera_translation
from meva.motion.bvh import forward_kinematics, parse_bvh

W, H = 1080, 1920


def _cameras(n: int = 7) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(3)
    cam = np.stack([rng.uniform(0.5, 1.5, n), rng.normal(0, 0.2, n), rng.normal(0, 0.2, n)], 1)
    side = rng.uniform(200, 900, n)
    boxes = np.stack([rng.uniform(0, W, n), rng.uniform(0, H, n), side, side], 1)
    return cam, boxes


def test_orig_cam_puts_every_point_where_the_crop_camera_does() -> None:
    cam, boxes = _cameras()
    orig = orig_camera(cam, boxes, (W, H)).astype(np.float64)
    X = np.random.default_rng(4).normal(0, 0.5, (7, 2))  # body-frame x, y (metres)
    b = boxes[:, 2]
    pixel = boxes[:, :2] + cam[:, :1] * (X + cam[:, 1:]) * b[:, None] / 2  # through the crop
    normalised = (pixel - np.array([W, H]) / 2) / (np.array([W, H]) / 2)
    np.testing.assert_allclose(normalised[:, 0], orig[:, 0] * (X[:, 0] + orig[:, 2]), atol=1e-5)
    np.testing.assert_allclose(normalised[:, 1], orig[:, 1] * (X[:, 1] + orig[:, 3]), atol=1e-5)
    assert np.isnan(orig_camera(cam, None, (W, H))).all()


def test_transl_projects_the_root_to_the_crop_cameras_pixel() -> None:
    cam, boxes = _cameras()
    f = 1500.0
    t = camera_frame_translation(cam, boxes, (W, H), focal_px=f).astype(np.float64)
    u = W / 2 + f * t[:, 0] / t[:, 2]
    v = H / 2 + f * t[:, 1] / t[:, 2]
    b = boxes[:, 2]
    np.testing.assert_allclose(u, boxes[:, 0] + cam[:, 0] * cam[:, 1] * b / 2, rtol=1e-5)
    np.testing.assert_allclose(v, boxes[:, 1] + cam[:, 0] * cam[:, 2] * b / 2, rtol=1e-5)
    # Nearer when the person fills more of the image: depth ∝ 1 / (s·b).
    np.testing.assert_allclose(t[:, 2], 2 * f / (cam[:, 0] * b), rtol=1e-5)
    # Without boxes: the crop camera of the models.
    crop = camera_frame_translation(cam.astype(np.float32), None, None)
    np.testing.assert_allclose(crop, camera_translation(torch.from_numpy(cam).float()).numpy())


def test_the_bvh_round_trip_reproduces_the_body_joints() -> None:
    body = BodyModel.builtin()
    g = torch.Generator().manual_seed(0)
    rotmat = aa_to_rotmat(torch.randn(40, 24, 3, generator=g) * 0.7)
    betas = torch.randn(10, generator=g)
    transl = torch.randn(40, 3, generator=g) + torch.tensor([0.0, 0.0, 5.0])
    joints = body.joints(rotmat, betas.expand(40, 10), transl).numpy()
    text = smpl_bvh_text(rotmat.numpy(), body.rest_joints(betas).numpy(), transl.numpy(), 25.0)
    motion = parse_bvh(text, "roundtrip.bvh")
    assert motion.fps == 25.0 and motion.num_frames == 40
    assert motion.skeleton.names == sorted(motion.skeleton.names, key=motion.skeleton.names.index)
    _, positions = forward_kinematics(motion)
    order = [motion.skeleton.names.index(n) for n in SMPL24_NAMES]
    error = np.linalg.norm(
        positions[:, order] / BVH_UNITS_PER_METRE - joints @ CAMERA_TO_BVH.T, axis=-1
    )
    assert error.max() < 1e-4  # 0.1 mm; the printed 6 decimals allow far less
    # The parents are SMPL's, by name.
    parents = motion.skeleton.parents
    assert motion.skeleton.names[parents[motion.skeleton.index("l_wrist")]] == "l_elbow"


def test_the_bvh_writer_and_the_npz_refuse_wrong_shapes(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match=r"rotmat: expected \(T, 24, 3, 3\)"):
        smpl_bvh_text(np.zeros((3, 23, 3, 3)), np.zeros((24, 3)), np.zeros((3, 3)), 30.0)
    with pytest.raises(ValueError, match="fps: expected a positive"):
        smpl_bvh_text(np.tile(np.eye(3), (2, 24, 1, 1)), np.zeros((24, 3)), np.zeros((2, 3)), 0)
    with pytest.raises(ValueError, match="missing keys"):
        write_npz(tmp_path / "x.npz", {"pose": np.zeros((2, 72))})
