"""3DPW sequence pickles (Python 2, latin-1) → per-person camera-frame clips with valid masks."""

from __future__ import annotations

import os

import numpy as np
import pytest
import torch
from scipy.spatial.transform import Rotation
from video_fixtures import write_py2_pickle

from meva.geometry.body import BodyModel
from meva.safe_pickle import UnsafePickleError
from meva.video.threedpw import read_3dpw_sequence, read_3dpw_split

N = 40


def _sequence_dict(rng: np.random.Generator, people: int = 2) -> dict:
    """A 3DPW sequence file's contents, with its real keys, shapes and list-per-person layout."""
    cam = np.tile(np.eye(4), (N, 1, 1))
    cam[:, :3, :3] = Rotation.random(N, random_state=1).as_matrix()
    cam[:, :3, 3] = rng.normal(size=(N, 3)) + np.array([0.0, 0.0, 4.0])
    cam[7] = 0.0  # an invalid frame whose extrinsics are not a rotation
    valid = [np.ones(N, dtype=bool) for _ in range(people)]
    for v in valid:
        v[[3, 7]] = False
    return {
        "sequence": "courtyard_dancing_00",
        "betas": [rng.normal(size=300) for _ in range(people)],
        "poses": [rng.normal(scale=0.3, size=(N, 72)) for _ in range(people)],
        "trans": [rng.normal(size=(N, 3)) for _ in range(people)],
        "poses2d": [rng.uniform(0, 1000, size=(N, 3, 18)) for _ in range(people)],
        "jointPositions": [rng.normal(size=(N, 72)) for _ in range(people)],
        "cam_poses": cam,
        "cam_intrinsics": np.array([[1960.0, 0, 540], [0, 1970.0, 960], [0, 0, 1]]),
        "img_frame_ids": np.arange(N),
        "campose_valid": valid,
        "genders": ["f", "m"][:people],
    }


def test_persons_get_camera_frame_roots_and_the_valid_mask(tmp_path):
    rng = np.random.default_rng(0)
    data = _sequence_dict(rng)
    path = write_py2_pickle(data, tmp_path / "courtyard_dancing_00.pkl")
    body = BodyModel.builtin().double()
    people = read_3dpw_sequence(path, body=body)
    assert len(people) == 2
    person = people[1]
    assert person.clip.name == "courtyard_dancing_00_1" and person.gender == "m"
    assert person.clip.fps == 30.0 and person.clip.source == "3dpw"
    np.testing.assert_array_equal(person.valid, data["campose_valid"][1])
    np.testing.assert_allclose(person.clip.betas, data["betas"][1][:10], rtol=1e-6)
    np.testing.assert_allclose(person.keypoints2d, data["poses2d"][1].transpose(0, 2, 1))
    # Body joints from the camera-frame clip = the camera applied to the world-frame joints.
    betas = torch.as_tensor(data["betas"][1][:10])
    world = body.joints(
        torch.as_tensor(data["poses"][1].reshape(N, 24, 3)),
        betas,
        torch.as_tensor(data["trans"][1]),
    ).numpy()
    cam = data["cam_poses"]
    camera = body.joints(
        torch.as_tensor(person.clip.poses, dtype=torch.float64),
        betas,
        torch.as_tensor(person.clip.trans, dtype=torch.float64),
    ).numpy()
    expected = np.einsum("tij,tnj->tni", cam[:, :3, :3], world) + cam[:, None, :3, 3]
    ok = person.valid
    np.testing.assert_allclose(camera[ok], expected[ok], atol=2e-5)
    assert np.isfinite(person.clip.poses).all()  # frame 7's broken camera was replaced
    np.testing.assert_allclose(
        person.clip.poses[:, 1:].reshape(N, -1), data["poses"][1][:, 3:], rtol=1e-5, atol=1e-6
    )


def test_world_frame_keeps_the_stored_poses(tmp_path):
    data = _sequence_dict(np.random.default_rng(1), people=1)
    path = write_py2_pickle(data, tmp_path / "seq.pkl")
    (person,) = read_3dpw_sequence(path, frame="world")
    np.testing.assert_allclose(
        person.clip.poses.reshape(N, 72), data["poses"][0], rtol=1e-6, atol=1e-7
    )
    np.testing.assert_allclose(person.clip.trans, data["trans"][0], rtol=1e-6, atol=1e-7)


def test_bad_files_name_the_file_and_the_key(tmp_path):
    data = _sequence_dict(np.random.default_rng(2), people=1)
    no_valid = {k: v for k, v in data.items() if k != "campose_valid"}
    with pytest.raises(ValueError, match=r"a\.pkl.*missing key.*campose_valid"):
        read_3dpw_sequence(write_py2_pickle(no_valid, tmp_path / "a.pkl"))
    short = dict(data, trans=[data["trans"][0][:-1]])
    with pytest.raises(ValueError, match=r"b\.pkl.*'trans'\[0\].*shape \(40, 3\)"):
        read_3dpw_sequence(write_py2_pickle(short, tmp_path / "b.pkl"))
    bad_valid = dict(data, cam_poses=np.zeros((N, 4, 4)))
    with pytest.raises(ValueError, match=r"c\.pkl.*'cam_poses' frame 0 is marked valid"):
        read_3dpw_sequence(write_py2_pickle(bad_valid, tmp_path / "c.pkl"))


class _Exploit:
    def __reduce__(self):
        return (os.system, ("echo pwned > pwned.txt",))


def test_a_pickle_importing_anything_beyond_numpy_is_refused(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    data = dict(_sequence_dict(np.random.default_rng(3), people=1), poses=[_Exploit()])
    path = write_py2_pickle(data, tmp_path / "evil.pkl")
    with pytest.raises(UnsafePickleError, match=r"evil\.pkl.*system.*key 'poses'"):
        read_3dpw_sequence(path)
    assert not (tmp_path / "pwned.txt").exists()


def test_split_folder_layout(tmp_path):
    folder = tmp_path / "sequenceFiles" / "validation"
    folder.mkdir(parents=True)
    for i in range(2):
        data = dict(_sequence_dict(np.random.default_rng(10 + i), people=1), sequence=f"s{i}")
        write_py2_pickle(data, folder / f"s{i}.pkl")
    people = read_3dpw_split(tmp_path, "val")
    assert [p.clip.name for p in people] == ["s0_0", "s1_0"]
    with pytest.raises(FileNotFoundError, match="test"):
        read_3dpw_split(tmp_path, "test")
