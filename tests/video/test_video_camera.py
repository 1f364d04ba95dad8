"""Camera model: look-at frames, SMPL root/translation to camera frame, projection, crops."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from scipy.spatial.transform import Rotation

from meva.video.camera import (
    CameraIntrinsics,
    CameraPlacement,
    CameraTrack,
    bbox_from_keypoints,
    camera_track,
    fit_weak_perspective,
    look_at,
    normalize_to_crop,
    project_points,
    smpl_to_camera,
    weak_perspective_project,
)

INTRINSICS = CameraIntrinsics(focal_px=1000.0, width=800, height=600)


def test_look_at_is_a_level_opencv_frame_aimed_at_the_target():
    rng = np.random.default_rng(0)
    position = rng.uniform(-5, 5, size=(6, 3))
    target = rng.uniform(-1, 1, size=(6, 3))
    R, t = look_at(position, target)
    np.testing.assert_allclose(
        R @ np.swapaxes(R, -1, -2), np.broadcast_to(np.eye(3), R.shape), atol=1e-12
    )
    np.testing.assert_allclose(np.linalg.det(R), 1.0, atol=1e-12)
    target_cam = np.einsum("nij,nj->ni", R, target) + t
    np.testing.assert_allclose(target_cam[:, :2], 0.0, atol=1e-12)
    np.testing.assert_allclose(target_cam[:, 2], np.linalg.norm(target - position, axis=1))
    # Level horizon: the camera's x axis is horizontal; +Y (down) has a negative world-up part.
    np.testing.assert_allclose(R[:, 0, 1], 0.0, atol=1e-12)
    assert (R[:, 1, 1] < 0).all()


def test_look_at_refuses_a_vertical_optical_axis():
    with pytest.raises(ValueError, match="straight up or down"):
        look_at(np.array([0.0, 3.0, 0.0]), np.array([0.0, 0.0, 0.0]))


def _pose_points(root_aa, trans, J0, points):
    """SMPL's rigid root transform of rest points: R_root (x − J0) + J0 + trans."""
    R = Rotation.from_rotvec(root_aa).as_matrix()
    return np.einsum("tij,nj->tni", R, points - J0) + J0 + trans[:, None]


def test_smpl_to_camera_reproduces_camera_frame_points_exactly():
    rng = np.random.default_rng(1)
    T = 7
    root_aa = Rotation.random(T, random_state=2).as_rotvec()
    trans = rng.normal(size=(T, 3))
    J0 = np.array([0.01, -0.22, 0.03])
    rest_points = rng.normal(size=(5, 3))
    R_cam = Rotation.random(T, random_state=3).as_matrix()
    t_cam = rng.normal(size=(T, 3)) + np.array([0, 0, 5])
    track = CameraTrack(rotation=R_cam, translation=t_cam, intrinsics=INTRINSICS)
    root_c, trans_c = smpl_to_camera(root_aa, trans, J0, R_cam, t_cam)
    expected = track.world_to_camera(_pose_points(root_aa, trans, J0, rest_points))
    np.testing.assert_allclose(_pose_points(root_c, trans_c, J0, rest_points), expected, atol=1e-10)
    # Ignoring the rest pelvis (J0 = 0) would be wrong by (R − I) J0.
    root_0, trans_0 = smpl_to_camera(root_aa, trans, np.zeros(3), R_cam, t_cam)
    wrong = _pose_points(root_0, trans_0, J0, rest_points)
    assert np.abs(wrong - expected).max() > 0.05


def test_follow_camera_keeps_distance_height_and_orbits_at_the_pan_rate():
    T, fps = 90, 30.0
    root = np.stack([np.linspace(0, 3, T), np.full(T, 0.9), np.zeros(T)], axis=1)
    placement = CameraPlacement(
        distance=4.0, height=1.5, heading=0.3, pan_rate=0.2, follow=True, follow_seconds=0.5
    )
    track = camera_track(placement, root, fps, INTRINSICS)
    centres = track.centres
    np.testing.assert_allclose(centres[:, 1], 1.5)
    # The camera trails a lagging (exponentially smoothed) copy of the root, standing back
    # by the subject's largest lead towards it.
    alpha = 1 - np.exp(-1 / (fps * placement.follow_seconds))
    target = root.copy()
    for i in range(1, T):
        target[i] = target[i - 1] + alpha * (root[i] - target[i - 1])
    heading = placement.heading + placement.pan_rate * np.arange(T) / fps
    direction = np.stack([np.sin(heading), np.zeros(T), np.cos(heading)], axis=1)
    lead = max(0.0, ((root - target) * direction).sum(axis=1).max())
    assert lead > 0.1  # the walking subject does lead the smoothed target towards the camera
    np.testing.assert_allclose(np.linalg.norm((centres - target)[:, [0, 2]], axis=1), 4.0 + lead)
    root_cam = track.world_to_camera(root[:, None])[:, 0]
    assert root_cam[:, 2].min() >= 4.0 - 1e-9
    target_cam = track.world_to_camera(target[:, None])[:, 0]
    np.testing.assert_allclose(target_cam[:, :2], 0.0, atol=1e-9)
    # The optical axis's horizontal direction points from the camera back along −heading.
    forward = track.rotation[:, 2]
    np.testing.assert_allclose(np.arctan2(-forward[:, 0], -forward[:, 2]), heading, atol=1e-9)


def test_studio_camera_stands_still_and_outside_the_trajectory():
    T = 60
    angle = np.linspace(0, 2 * np.pi, T)
    root = np.stack([2 * np.cos(angle), np.full(T, 0.9), 2 * np.sin(angle)], axis=1)
    placement = CameraPlacement(distance=1.5, height=1.2, heading=1.0)
    track = camera_track(placement, root, 30.0, INTRINSICS)
    np.testing.assert_allclose(
        track.rotation, np.broadcast_to(track.rotation[0], track.rotation.shape)
    )
    depth = track.world_to_camera(root[:, None])[:, 0, 2]
    assert depth.min() > 1.4


def test_project_points_matches_the_calibration_matrix_and_refuses_points_behind():
    rng = np.random.default_rng(4)
    points = rng.normal(size=(3, 4, 3)) + np.array([0, 0, 6])
    uvw = points @ INTRINSICS.matrix.T
    np.testing.assert_allclose(project_points(points, INTRINSICS), uvw[..., :2] / uvw[..., 2:])
    with pytest.raises(ValueError, match="behind"):
        project_points(np.array([[0.0, 0.0, -1.0]]), INTRINSICS)


def test_bbox_is_a_scaled_square_and_normalisation_maps_it_to_unit_range():
    kp = np.array([[[100.0, 50.0], [140.0, 250.0], [120.0, 120.0], [900.0, 900.0]]])
    conf = np.array([[1.0, 1.0, 0.5, 0.0]])
    box = bbox_from_keypoints(kp[..., :2], scale=1.2, confidence=conf)
    np.testing.assert_allclose(box, [[120.0, 150.0, 240.0, 240.0]])
    corners = np.array([[[0.0, 30.0], [240.0, 270.0]]])
    np.testing.assert_allclose(normalize_to_crop(corners, box), [[[-1.0, -1.0], [1.0, 1.0]]])
    np.testing.assert_allclose(
        normalize_to_crop(corners, box, scale=2.0), [[[-0.5, -0.5], [0.5, 0.5]]]
    )
    with pytest.raises(ValueError, match="no visible keypoint"):
        bbox_from_keypoints(kp, confidence=np.zeros((1, 4)))


def test_weak_perspective_matches_the_reference_formula_and_the_fit_inverts_it():
    cam = torch.tensor([[0.9, 0.1, -0.2], [1.3, -0.05, 0.3]], dtype=torch.float64)
    origin = torch.zeros(2, 1, 3, dtype=torch.float64)
    # A point at the origin lands at s·(tx, ty) exactly (the 1e-9 guard aside).
    np.testing.assert_allclose(
        weak_perspective_project(origin, cam)[:, 0].numpy(),
        (cam[:, :1] * cam[:, 1:]).numpy(),
        rtol=1e-8,
    )
    rng = np.random.default_rng(5)
    planar = np.concatenate([rng.normal(size=(2, 9, 2)) * 0.4, np.zeros((2, 9, 1))], axis=2)
    kp = weak_perspective_project(torch.from_numpy(planar), cam).numpy()
    np.testing.assert_allclose(fit_weak_perspective(planar, kp), cam.numpy(), rtol=1e-7)
    # Depth perturbs it only slightly at f = 5000 (tz ≈ 40 m).
    deep = planar.copy()
    deep[..., 2] = rng.normal(size=(2, 9)) * 0.2
    kp_deep = weak_perspective_project(torch.from_numpy(deep), cam).numpy()
    np.testing.assert_allclose(kp_deep, kp, atol=0.01)
