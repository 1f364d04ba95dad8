"""The video losses on hand-computed cases: confidences, pelvis centring, label selection,
rotation-matrix pose term, weights."""

from __future__ import annotations

import math

import pytest
import torch

from meva.geometry.rotations import aa_to_rotmat
from meva.training.video_losses import VideoLoss

N, T = 2, 3


def _batch(**changes) -> dict[str, torch.Tensor]:
    g = torch.Generator().manual_seed(0)
    batch = {
        "kp2d": torch.cat([torch.rand(N, T, 14, 2, generator=g), torch.ones(N, T, 14, 1)], -1),
        "joints3d": torch.randn(N, T, 14, 3, generator=g),
        "pose": 0.3 * torch.randn(N, T, 72, generator=g),
        "betas": torch.randn(N, T, 10, generator=g),
        "w_3d": torch.ones(N, T),
        "w_smpl": torch.ones(N, T),
    }
    batch.update(changes)
    return batch


def _perfect(batch: dict[str, torch.Tensor]) -> dict[str, torch.Tensor]:
    return {
        "kp2d": batch["kp2d"][..., :2].clone(),
        "joints3d": batch["joints3d"].clone(),
        "rotmat": aa_to_rotmat(batch["pose"].reshape(N, T, 24, 3)),
        "shape": batch["betas"].clone(),
    }


def test_perfect_prediction_has_zero_loss_in_every_term() -> None:
    batch = _batch()
    total, terms = VideoLoss()(_perfect(batch), batch)
    assert total.item() == pytest.approx(0.0, abs=1e-10)
    assert set(terms) == {"kp2d", "kp3d", "pose", "shape"}


def test_2d_term_weights_by_confidence_and_averages_over_all_elements() -> None:
    batch = _batch()
    batch["kp2d"][..., 2] = 0.0
    batch["kp2d"][0, 0, 0, 2] = 0.5  # one keypoint with confidence 0.5
    pred = _perfect(batch)
    pred["kp2d"] = pred["kp2d"] + 2.0  # error 2 in x and y everywhere
    terms = VideoLoss().terms(pred, batch)
    assert terms["kp2d"].item() == pytest.approx(0.5 * (4 + 4) / (N * T * 14 * 2))


def test_3d_term_is_pelvis_centred_and_counts_only_frames_with_3d_labels() -> None:
    batch = _batch(w_3d=torch.tensor([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0]]))
    pred = _perfect(batch)
    pred["joints3d"] = pred["joints3d"] + torch.tensor([5.0, -1.0, 2.0])  # a global shift
    assert VideoLoss().terms(pred, batch)["kp3d"].item() == pytest.approx(0.0, abs=1e-10)
    pred["joints3d"][0, 0, 7] += torch.tensor([0.3, 0.0, 0.0])  # one joint, a labelled frame
    pred["joints3d"][1, 1] += 10.0 * torch.randn(14, 3)  # garbage in an unlabelled frame
    kp3d = VideoLoss().terms(pred, batch)["kp3d"].item()
    # Joint 7 is not a hip, so centring leaves its 0.3 m error: 0.09 over 14·3 elements of
    # one of the two labelled frames.
    assert kp3d == pytest.approx(0.09 / (14 * 3) / 2, rel=1e-5)


def test_pose_term_compares_rotation_matrices_of_labelled_frames() -> None:
    batch = _batch(w_smpl=torch.tensor([[0.0, 1.0, 0.0], [0.0, 0.0, 0.0]]))
    pred = _perfect(batch)
    quarter = aa_to_rotmat(torch.tensor([0.0, 0.0, math.pi / 2]))
    pred["rotmat"] = pred["rotmat"].clone()
    pred["rotmat"][0, 1, 5] = pred["rotmat"][0, 1, 5] @ quarter  # 90° off at one joint
    pred["rotmat"][1, 2] = torch.eye(3)  # unlabelled frame: ignored
    pred["shape"][0, 0] += 3.0  # unlabelled frame: ignored
    terms = VideoLoss().terms(pred, batch)
    # ‖R·Rz(90°) − R‖² = ‖Rz(90°) − I‖² = 4 (rotations preserve the norm); over 24·9 elements.
    assert terms["pose"].item() == pytest.approx(4 / (24 * 9), rel=1e-5)
    assert terms["shape"].item() == pytest.approx(0.0, abs=1e-10)


def test_samples_without_labels_contribute_nothing_and_keep_the_graph() -> None:
    batch = _batch(w_3d=torch.zeros(N, T), w_smpl=torch.zeros(N, T))
    pred = {k: v.requires_grad_(True) if v.is_floating_point() else v
            for k, v in _perfect(batch).items()}  # fmt: skip
    pred["joints3d"] = pred["joints3d"] + 1.0
    total, terms = VideoLoss()(pred, batch)
    assert terms["kp3d"] == 0 and terms["pose"] == 0 and terms["shape"] == 0
    total.backward()  # still differentiable


def test_total_is_the_configured_weighted_sum() -> None:
    batch = _batch()
    pred = _perfect(batch)
    pred["kp2d"] = pred["kp2d"] + 0.1
    pred["joints3d"] = pred["joints3d"] * 1.1
    pred["shape"] = pred["shape"] + 0.2
    weights = {"w_2d": 1.0, "w_3d": 2.0, "w_pose": 3.0, "w_shape": 4.0}
    total, terms = VideoLoss(**weights)(pred, batch)
    expected = terms["kp2d"] + 2 * terms["kp3d"] + 3 * terms["pose"] + 4 * terms["shape"]
    assert total.item() == pytest.approx(expected.item())
    default_total, _ = VideoLoss()(pred, batch)
    expected = (
        300 * terms["kp2d"] + 300 * terms["kp3d"] + 60 * terms["pose"] + 0.06 * terms["shape"]
    )
    assert default_total.item() == pytest.approx(expected.item())
    with pytest.raises(ValueError, match="w_shape"):
        VideoLoss(w_shape=-1.0)


def test_missing_keys_and_bad_shapes_are_named() -> None:
    batch = _batch()
    pred = _perfect(batch)
    del pred["rotmat"]
    with pytest.raises(KeyError, match="rotmat"):
        VideoLoss()(pred, batch)
    with pytest.raises(ValueError, match=r"x, y, confidence"):
        VideoLoss()(_perfect(batch), {**batch, "kp2d": batch["kp2d"][..., :2]})
