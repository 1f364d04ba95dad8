"""The ``stage=body`` job (meva.geometry.demo) and its random human-like poses."""

from __future__ import annotations

import logging
from pathlib import Path

import numpy as np
import pytest
import torch
from omegaconf import OmegaConf

from meva.geometry.body import BodyModel
from meva.geometry.builtin_body import builtin_arrays
from meva.geometry.demo import _joint_ranges_rad, body_demo, random_human_poses
from meva.geometry.joints import SMPL_PARENTS


def _cfg(frames: int = 200, seed: int = 0, **body: object) -> OmegaConf:
    body_cfg = {"source": "builtin", "model_path": None, "h36m_regressor_path": None, **body}
    return OmegaConf.create({"body": body_cfg, "body_demo": {"frames": frames, "seed": seed}})


def test_random_poses_are_seeded_and_within_their_ranges() -> None:
    a, b, c = random_human_poses(500, 3), random_human_poses(500, 3), random_human_poses(500, 4)
    assert a.shape == (500, 24, 3) and a.dtype == torch.float32
    assert torch.equal(a, b) and not torch.equal(a, c)
    ranges = _joint_ranges_rad()
    # no joint turns further than its three ranges allow together
    bound = np.abs(ranges).max(axis=-1).sum(axis=-1)
    angle = a.double().norm(dim=-1).numpy()
    assert (angle[:, 1:] <= bound[1:] + 1e-5).all()
    # knees bend one way only (about +x), elbows forward (left about −y, right about +y)
    knees = a[:, [4, 5]].double()
    assert (knees[..., 0] > -0.01).all() and (knees[..., 0].amax() > 2.0)
    assert (knees[..., 1:].abs() < 0.15).all()
    assert (a[:, 18, 1] < 0.15).all() and (a[:, 19, 1] > -0.15).all()
    assert a[:, 18, 1].amin() < -2.0 and a[:, 19, 1].amax() > 2.0
    # the right side's ranges mirror the left's
    assert np.allclose(ranges[4], ranges[5])
    assert np.allclose(ranges[18, 1], -ranges[19, 1, ::-1])
    assert np.allclose(ranges[16, 0], ranges[17, 0])
    with pytest.raises(ValueError, match="frames: expected a positive number"):
        random_human_poses(0, 0)


def test_body_demo_reports_real_statistics(caplog: pytest.LogCaptureFixture) -> None:
    with caplog.at_level(logging.INFO, logger="meva.geometry.demo"):
        stats = body_demo(_cfg())
    assert stats["frames"] == 200 and stats["source"] == "builtin"
    assert 1.65 < stats["height_m"] < 1.75
    assert stats["bone_length_max_deviation_m"] < 1e-5
    assert len(stats["bone_lengths_m"]) == 23 and 0.3 < stats["bone_lengths_m"]["l_knee"] < 0.5
    assert stats["joints_seconds"] > 0 and stats["skinned_frames"] == 200
    ranges = stats["joint_ranges_m"]
    assert ranges["pelvis"]["min"] == pytest.approx([0, 0, 0], abs=1e-6)
    # the sampled hips flex up to 90°: the knee reaches forward (+z) in the pelvis frame
    assert ranges["l_knee"]["max"][2] > 0.25 and ranges["l_knee"]["min"][1] < -0.4
    assert stats["lowest_vertex_m"] < -0.5
    text = caplog.text
    assert "Standing height" in text and "Bone lengths invariant" in text and "l_wrist" in text


def test_body_demo_runs_a_model_file(tmp_path: Path) -> None:
    arrays = builtin_arrays()
    path = tmp_path / "SMPL_NEUTRAL.npz"
    np.savez(path, v_template=arrays.v_template, shapedirs=arrays.shapedirs,
             posedirs=np.zeros((arrays.num_vertices, 3, 207)), J_regressor=arrays.J_regressor,
             weights=arrays.weights, f=arrays.faces,
             kintree_table=np.stack([np.asarray(SMPL_PARENTS), np.arange(24)]))  # fmt: skip
    from_file = body_demo(_cfg(frames=50, source="file", model_path=str(path)))
    builtin = body_demo(_cfg(frames=50))
    assert from_file["source"] == str(path)
    assert from_file["height_m"] == pytest.approx(builtin["height_m"], abs=1e-6)
    assert from_file["bone_lengths_m"] == pytest.approx(builtin["bone_lengths_m"], abs=1e-6)
    pose = random_human_poses(8, 1)
    loaded, builtin_body = BodyModel.from_file(path), BodyModel.builtin()
    assert torch.allclose(loaded(pose).vertices, builtin_body(pose).vertices, atol=1e-5)


def test_body_demo_rejects_a_bad_source() -> None:
    with pytest.raises(ValueError, match=r"body\.source: expected 'builtin' or 'file'"):
        body_demo(_cfg(source="smplx"))
