"""Loading SMPL model files in the official layout (.pkl with chumpy objects, .npz) and LBS on them.

The test writes a small model in the official layout: a dict with chumpy ``Ch`` objects for
``v_template`` and ``shapedirs`` (from a throwaway fake ``chumpy.ch`` module that is removed from
``sys.modules`` before loading, as chumpy is not installed), a ``scipy.sparse`` CSC
``J_regressor``, ``kintree_table`` with the root's parent as 2³²−1, uint32 faces and the extra keys
of the real files. The LBS output is compared with an independent NumPy/SciPy implementation
(4×4 transforms chained joint by joint, a per-vertex blend) with non-zero pose correctives.
"""

from __future__ import annotations

import contextlib
import os
import pickle
import sys
import types
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest
import scipy.sparse
import torch
from scipy.spatial.transform import Rotation

from meva.geometry.body import BodyModel
from meva.geometry.joints import H36M17_TO_COMMON14, SMPL_PARENTS
from meva.safe_pickle import UnsafePickleError

V = 150  # vertices of the small test model
NUM_SHAPEDIRS = 16  # more than 10, as SMPL 1.1 files have 300: the loader keeps the first 10
ROOT_PARENT = np.uint32(2**32 - 1)


def _small_model(seed: int = 0) -> dict[str, np.ndarray | scipy.sparse.csc_matrix]:
    """SMPL-layout arrays of a random 150-vertex body (every joint owns some vertices)."""
    rng = np.random.default_rng(seed)
    owner = np.arange(V) % 24
    joints = np.cumsum(rng.normal(scale=0.15, size=(24, 3)), axis=0)
    template = joints[owner] + rng.normal(scale=0.05, size=(V, 3))
    weights = rng.uniform(0, 0.2, size=(V, 24)) * (rng.uniform(size=(V, 24)) < 0.1)
    weights[np.arange(V), owner] += 1.0
    weights /= weights.sum(axis=1, keepdims=True)
    regressor = np.zeros((24, V))
    regressor[owner, np.arange(V)] = rng.uniform(0.5, 1.0, size=V)
    regressor /= regressor.sum(axis=1, keepdims=True)
    return {
        "v_template": template,
        "shapedirs": rng.normal(scale=0.01, size=(V, 3, NUM_SHAPEDIRS)),
        "posedirs": rng.normal(scale=0.01, size=(V, 3, 207)),
        "J_regressor": scipy.sparse.csc_matrix(regressor),
        "weights": weights,
        "kintree_table": np.stack(
            [
                np.array([ROOT_PARENT, *SMPL_PARENTS[1:]], dtype=np.uint32),
                np.arange(24, dtype=np.uint32),
            ]
        ),
        "f": rng.integers(0, V, size=(200, 3)).astype(np.uint32),
    }


@contextlib.contextmanager
def _fake_chumpy() -> Iterator[type]:
    """A throwaway ``chumpy.ch.Ch`` that pickles like chumpy's (its __dict__ minus caches)."""

    class Ch:
        def __init__(self, x: np.ndarray) -> None:
            self.x = np.asarray(x, dtype=np.float64)
            self._dirty_vars: set[str] = set()
            self._itr = None
            self._make_dense = False
            self._make_sparse = False
            self._depends_on_deps: dict = {}
            self._parents: dict = {}
            self._cache = {"r": None}

        def __getstate__(self) -> dict:
            state = dict(self.__dict__)
            del state["_parents"], state["_cache"]
            return state

    Ch.__module__, Ch.__qualname__ = "chumpy.ch", "Ch"
    package, module = types.ModuleType("chumpy"), types.ModuleType("chumpy.ch")
    module.Ch, package.ch = Ch, module
    sys.modules["chumpy"], sys.modules["chumpy.ch"] = package, module
    try:
        yield Ch
    finally:
        del sys.modules["chumpy"], sys.modules["chumpy.ch"]


def _write_official_pkl(path: Path, model: dict, protocol: int) -> None:
    with _fake_chumpy() as Ch:
        content = dict(model)
        content["v_template"] = Ch(model["v_template"])
        content["shapedirs"] = Ch(model["shapedirs"])
        content.update({
            "J": model["J_regressor"] @ model["v_template"],
            "bs_style": "lbs",
            "bs_type": "lrotmin",
            "vert_sym_idxs": np.arange(V),
            "weights_prior": model["weights"],
            "J_regressor_prior": model["J_regressor"],
            "pose_training_info": {"num_subjects": 1},
        })  # fmt: skip
        with path.open("wb") as f:
            pickle.dump(content, f, protocol=protocol)
    assert "chumpy" not in sys.modules and "chumpy.ch" not in sys.modules


@pytest.fixture(scope="module")
def model() -> dict:
    return _small_model()


@pytest.fixture(scope="module")
def files(model: dict, tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    root = tmp_path_factory.mktemp("smpl")
    paths = {"pkl2": root / "SMPL_NEUTRAL.pkl", "pkl0": root / "SMPL_proto0.pkl",
             "npz": root / "SMPL_NEUTRAL.npz", "h36m": root / "J_regressor_h36m.npy"}  # fmt: skip
    _write_official_pkl(paths["pkl2"], model, protocol=2)
    _write_official_pkl(paths["pkl0"], model, protocol=0)
    dense = {k: (v.toarray() if scipy.sparse.issparse(v) else v) for k, v in model.items()}
    np.savez(paths["npz"], **dense)
    h36m = np.random.default_rng(1).uniform(size=(17, V))
    np.save(paths["h36m"], h36m / h36m.sum(axis=1, keepdims=True))
    return paths


def _reference_lbs(model: dict, pose: np.ndarray, betas: np.ndarray, transl: np.ndarray):
    """Vertices (V, 3) and joints (24, 3) of one frame, written independently of meva."""
    regressor = model["J_regressor"].toarray()
    v_shaped = model["v_template"] + model["shapedirs"][..., :10] @ betas
    rest = regressor @ v_shaped
    R = Rotation.from_rotvec(pose).as_matrix()
    v_posed = v_shaped + model["posedirs"] @ (R[1:] - np.eye(3)).reshape(-1)
    chain: list[np.ndarray] = []
    for j, p in enumerate(SMPL_PARENTS):
        local = np.eye(4)
        local[:3, :3], local[:3, 3] = R[j], rest[j] - (rest[p] if p >= 0 else 0.0)
        chain.append(local if p < 0 else chain[p] @ local)
    skin = []
    for j in range(24):
        unposed = np.eye(4)
        unposed[:3, 3] = -rest[j]
        skin.append(chain[j] @ unposed)
    homogeneous = np.concatenate([v_posed, np.ones((V, 1))], axis=1)
    vertices = np.zeros((V, 3))
    for v in range(V):
        blend = sum(model["weights"][v, j] * skin[j] for j in range(24))
        vertices[v] = (blend @ homogeneous[v])[:3]
    joints = np.stack([c[:3, 3] for c in chain])
    return vertices + transl, joints + transl


@pytest.mark.parametrize("key", ["pkl2", "pkl0", "npz"])
def test_official_layout_loads(files: dict[str, Path], model: dict, key: str) -> None:
    assert "chumpy" not in sys.modules
    body = BodyModel.from_file(files[key])
    assert body.num_vertices == V and body.source == str(files[key])
    assert body.parents == SMPL_PARENTS
    assert body.has_posedirs and not body.has_h36m_regressor
    assert np.allclose(body.v_template.numpy(), model["v_template"], atol=1e-6)
    assert np.allclose(body.shapedirs.numpy(), model["shapedirs"][..., :10].reshape(V * 3, 10))
    assert np.allclose(body.J_regressor.numpy(), model["J_regressor"].toarray(), atol=1e-7)
    assert torch.equal(body.faces, torch.as_tensor(model["f"].astype(np.int64)))


def test_lbs_on_a_loaded_model_matches_an_independent_reference(
    files: dict[str, Path], model: dict
) -> None:
    body = BodyModel.from_file(files["pkl2"]).double()
    rng = np.random.default_rng(2)
    pose, betas, transl = (
        rng.normal(scale=0.5, size=(3, 24, 3)),
        rng.normal(size=(3, 10)),
        rng.normal(size=(3, 3)),
    )
    out = body(torch.as_tensor(pose), torch.as_tensor(betas), torch.as_tensor(transl))
    for i in range(3):
        vertices, joints = _reference_lbs(model, pose[i], betas[i], transl[i])
        assert np.allclose(out.vertices[i].numpy(), vertices, atol=1e-10)
        assert np.allclose(out.joints[i].numpy(), joints, atol=1e-10)
    # the pose correctives are applied: without them the vertices differ
    no_correctives = dict(model, posedirs=np.zeros_like(model["posedirs"]))
    vertices0, _ = _reference_lbs(no_correctives, pose[0], betas[0], transl[0])
    assert np.abs(out.vertices[0].numpy() - vertices0).max() > 1e-3


def test_pkl_and_npz_give_the_same_body(files: dict[str, Path]) -> None:
    a, b = BodyModel.from_file(files["pkl2"]), BodyModel.from_file(files["npz"])
    pose = 0.5 * torch.randn(4, 24, 3, generator=torch.Generator().manual_seed(3))
    assert torch.allclose(a(pose).vertices, b(pose).vertices, atol=1e-6)


def test_h36m_regressor_gives_h36m17_and_the_community_common14(files: dict[str, Path]) -> None:
    body = BodyModel.from_file(files["npz"], h36m_regressor_path=files["h36m"]).double()
    assert body.has_h36m_regressor
    pose = torch.as_tensor(np.random.default_rng(4).normal(scale=0.4, size=(2, 24, 3)))
    vertices = body(pose).vertices
    regressor = torch.as_tensor(np.load(files["h36m"]))
    h36m = body.h36m17(pose)
    assert torch.allclose(h36m, regressor @ vertices, atol=1e-10)
    assert torch.allclose(body.common14(pose), h36m[:, list(H36M17_TO_COMMON14)], atol=1e-10)


def test_common14_without_regressor_uses_the_head_top_vertex(files: dict[str, Path]) -> None:
    body = BodyModel.from_file(files["npz"]).double()
    head = np.flatnonzero(body.weights.numpy().argmax(axis=1) == 15)
    assert body.headtop_vertex in head
    assert body.v_template[body.headtop_vertex, 1] == body.v_template[head, 1].max()
    c14 = body.common14(torch.zeros(24, 3, dtype=torch.float64))
    assert torch.allclose(c14[13], body.v_template[body.headtop_vertex])


def test_missing_model_file_is_named(tmp_path: Path) -> None:
    with pytest.raises(FileNotFoundError, match=r"SMPL model file not found: .*nowhere\.pkl"):
        BodyModel.from_file(tmp_path / "nowhere.pkl")


def test_missing_regressor_file_is_named(files: dict[str, Path], tmp_path: Path) -> None:
    with pytest.raises(FileNotFoundError, match=r"H36M joint regressor file not found: .*no\.npy"):
        BodyModel.from_file(files["npz"], h36m_regressor_path=tmp_path / "no.npy")


def test_regressor_with_the_wrong_vertex_count_is_refused(files: dict, tmp_path: Path) -> None:
    path = tmp_path / "J_regressor_h36m.npy"
    np.save(path, np.ones((17, V + 1)))
    with pytest.raises(ValueError, match=rf"{path.name}: H36M regressor has {V + 1} columns"):
        BodyModel.from_file(files["npz"], h36m_regressor_path=path)


@pytest.mark.parametrize(
    ("change", "match"),
    [
        ({"weights": None}, r"missing SMPL keys \['weights'\]"),
        ({"v_template": np.zeros((V, 2))}, r"v_template must have shape \(N, 3\), got \(150, 2\)"),
        ({"shapedirs": np.zeros((V, 3, 4))}, r"shapedirs must have shape \(V, 3, ≥10\)"),
        ({"weights": np.zeros((V, 24))}, "weights rows must sum to 1"),
        ({"posedirs": np.zeros((V, 3, 200))}, r"posedirs must have shape \(150, 3, 207\)"),
        (
            {"kintree_table": np.zeros((2, 24), dtype=np.uint32)},
            "parents must be SMPL's 24-joint tree",
        ),
        ({"f": np.full((5, 3), V)}, r"faces index vertices outside \[0, 150\)"),
        ({"v_template": np.full((V, 3), np.nan)}, "v_template contains NaN"),
    ],
)
def test_bad_model_content_is_refused_naming_file_and_key(
    model: dict, tmp_path: Path, change: dict, match: str
) -> None:
    content = {k: (v.toarray() if scipy.sparse.issparse(v) else v) for k, v in model.items()}
    for key, value in change.items():
        if value is None:
            del content[key]
        else:
            content[key] = value
    path = tmp_path / "bad_model.npz"
    np.savez(path, **content)
    with pytest.raises((ValueError, TypeError), match=rf"bad_model\.npz: .*{match}"):
        BodyModel.from_file(path)


def test_wrong_suffix_is_refused(tmp_path: Path) -> None:
    path = tmp_path / "model.json"
    path.write_text("{}")
    with pytest.raises(
        ValueError, match=r"model\.json: expected an SMPL model file ending in \.pkl or \.npz"
    ):
        BodyModel.from_file(path)


class _Exploit:
    """Pickles into a call of os.system, as a malicious model file would."""

    def __init__(self, marker: Path) -> None:
        self.marker = marker

    def __reduce__(self) -> tuple:
        return (os.system, (f"touch {self.marker}",))


def test_a_malicious_model_pickle_is_refused(tmp_path: Path) -> None:
    marker = tmp_path / "pwned"
    path = tmp_path / "SMPL_EVIL.pkl"
    path.write_bytes(pickle.dumps({"v_template": _Exploit(marker)}, protocol=2))
    with pytest.raises(
        UnsafePickleError, match=r"SMPL_EVIL\.pkl: refusing .*forbidden global 'posix\.system'"
    ):
        BodyModel.from_file(path)
    assert not marker.exists()
