"""AMASS npz reading: SMPL-H → SMPL-24, frame rate, Z-up → Y-up, errors, folders as corpora."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import torch
from omegaconf import OmegaConf

from meva.geometry.body import BodyModel
from meva.motion.amass import Z_UP_TO_Y_UP, load_amass, load_amass_folder
from meva.motion.corpus import load_corpus

ROOT = Path(__file__).resolve().parents[2]


def _write(path: Path, frames: int = 120, fps: float = 60.0, seed: int = 0, **override) -> dict:
    rng = np.random.default_rng(seed)
    arrays = {
        "poses": rng.normal(scale=0.4, size=(frames, 156)),
        "trans": np.cumsum(rng.normal(scale=0.01, size=(frames, 3)), axis=0),
        "betas": rng.normal(size=16),
        "mocap_framerate": np.array(fps),
        "gender": np.array("female"),
        "dmpls": np.zeros((frames, 8)),
    }
    arrays.update(override)
    arrays = {k: v for k, v in arrays.items() if v is not None}
    path.parent.mkdir(parents=True, exist_ok=True)
    np.savez(path, **arrays)
    return arrays


def test_smplh_joints_map_to_smpl24_and_60fps_halves(tmp_path: Path) -> None:
    raw = _write(tmp_path / "CMU" / "01" / "01_01_poses.npz")
    clip = load_amass(tmp_path / "CMU" / "01" / "01_01_poses.npz", z_up=False)
    assert clip.num_frames == 60 and clip.fps == 30.0  # 120 frames at 60 fps → 60 at 30 fps
    smplh = raw["poses"][::2].reshape(60, 52, 3)
    np.testing.assert_allclose(clip.poses[:, :22], smplh[:, :22], atol=1e-6)
    np.testing.assert_allclose(clip.poses[:, 22], smplh[:, 22], atol=1e-6)  # left index1
    np.testing.assert_allclose(clip.poses[:, 23], smplh[:, 37], atol=1e-6)  # right index1
    np.testing.assert_allclose(clip.trans, raw["trans"][::2], atol=1e-6)
    np.testing.assert_allclose(clip.betas, raw["betas"][:10])
    assert (clip.source, clip.subject, clip.name) == ("amass", "01", "01_01_poses")
    native = load_amass(tmp_path / "CMU" / "01" / "01_01_poses.npz", target_fps=None)
    assert native.num_frames == 120 and native.fps == 60.0


def test_z_up_world_turns_into_y_up_rigidly(tmp_path: Path) -> None:
    _write(tmp_path / "s" / "a.npz", frames=10, fps=30.0)
    zup = load_amass(tmp_path / "s" / "a.npz", z_up=False)
    yup = load_amass(tmp_path / "s" / "a.npz", z_up=True)
    body = BodyModel.builtin().double()  # its rest pelvis is at the origin: the turn is exact
    with torch.no_grad():
        a = body.joints(
            torch.as_tensor(zup.poses, dtype=torch.float64),
            transl=torch.as_tensor(zup.trans, dtype=torch.float64),
        ).numpy()
        b = body.joints(
            torch.as_tensor(yup.poses, dtype=torch.float64),
            transl=torch.as_tensor(yup.trans, dtype=torch.float64),
        ).numpy()
    np.testing.assert_allclose(b, a @ Z_UP_TO_Y_UP.T, atol=1e-5)
    np.testing.assert_allclose(Z_UP_TO_Y_UP @ [0, 0, 1], [0, 1, 0])  # AMASS up → meva up
    np.testing.assert_array_equal(yup.poses[:, 1:], zup.poses[:, 1:])


def test_bad_files_name_the_file_and_the_problem(tmp_path: Path) -> None:
    _write(tmp_path / "noposes.npz", poses=None)
    with pytest.raises(ValueError, match=r"noposes\.npz: missing 'poses'"):
        load_amass(tmp_path / "noposes.npz")
    bad = np.zeros((20, 156))
    bad[5, 7] = np.nan
    _write(tmp_path / "nan.npz", frames=20, poses=bad)
    with pytest.raises(ValueError, match=r"nan\.npz: poses or trans contain NaN"):
        load_amass(tmp_path / "nan.npz")
    _write(tmp_path / "wrong.npz", frames=20, poses=np.zeros((20, 99)))
    with pytest.raises(ValueError, match=r"wrong\.npz: 'poses' must be SMPL-H \(T, 156\)"):
        load_amass(tmp_path / "wrong.npz")
    _write(tmp_path / "norate.npz", frames=20, mocap_framerate=None)
    with pytest.raises(ValueError, match=r"norate\.npz: missing the frame rate"):
        load_amass(tmp_path / "norate.npz")
    np.savez(tmp_path / "pickled.npz", poses=np.array([{"a": 1}], dtype=object))
    with pytest.raises(ValueError, match=r"pickled\.npz"):
        load_amass(tmp_path / "pickled.npz")
    with pytest.raises(FileNotFoundError, match=r"gone\.npz"):
        load_amass(tmp_path / "gone.npz")


def test_a_folder_is_a_corpus_split_by_subject(tmp_path: Path) -> None:
    root = tmp_path / "amass"
    for subject in range(12):
        for take in range(2):
            _write(root / "DS" / f"{subject:02d}" / f"{take}_poses.npz", frames=40, fps=120.0,
                   seed=subject * 10 + take)  # fmt: skip
        np.savez(root / "DS" / f"{subject:02d}" / "shape.npz", betas=np.zeros(16))
    clips = load_amass_folder(root)
    assert len(clips) == 24 and {c.subject for c in clips} == {f"DS/{s:02d}" for s in range(12)}
    assert all(c.num_frames == 10 for c in clips)  # 40 frames at 120 fps → 10 at 30 fps
    cfg = OmegaConf.load(ROOT / "conf" / "motion" / "amass.yaml")
    cfg.root = str(root)
    cfg.split.val_fraction, cfg.split.test_fraction = 0.25, 0.25
    splits = {s: load_corpus(cfg, s) for s in ("train", "val", "test")}
    assert sum(len(v) for v in splits.values()) == 24
    subjects = {s: {c.subject for c in v} for s, v in splits.items()}
    assert not (subjects["train"] & subjects["val"]) and not (subjects["val"] & subjects["test"])
    assert not (subjects["train"] & subjects["test"])
