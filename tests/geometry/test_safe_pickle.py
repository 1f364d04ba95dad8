"""The restricted unpickler: admits numpy/scipy.sparse data and builtins, refuses all else."""

from __future__ import annotations

import collections
import os
import pickle
import sys
import types
from pathlib import Path

import numpy as np
import pytest
import scipy.sparse

from meva.safe_pickle import CHUMPY_STAND_INS, StandIn, UnsafePickleError, load_pickle


def _write(tmp_path: Path, obj: object, protocol: int, name: str = "data.pkl") -> Path:
    path = tmp_path / name
    path.write_bytes(pickle.dumps(obj, protocol=protocol))
    return path


@pytest.mark.parametrize("protocol", range(pickle.HIGHEST_PROTOCOL + 1))
def test_numpy_and_builtin_data_round_trip(tmp_path: Path, protocol: int) -> None:
    data = {
        "float32": np.arange(12, dtype=np.float32).reshape(3, 4),
        "fortran": np.asfortranarray(np.arange(6.0).reshape(2, 3)),
        "int64": np.array([-1, 2**40]),
        "bool": np.array([True, False]),
        "strings": np.array(["vid_a", "vid_b"]),
        "objects": np.array([np.zeros(2), "x"], dtype=object),
        "scalar": np.float64(2.5),
        "int_scalar": np.int32(7),
        "nested": [(1, 2.0, "three"), {"four": b"\x00\xff"}],
        "set": {1, 2},
        "frozen": frozenset({"a"}),
        "ordered": collections.OrderedDict([("b", 1), ("a", 2)]),
        "complex": 1 + 2j,
        "bytearray": bytearray(b"ab"),
        "none": None,
    }
    loaded = load_pickle(_write(tmp_path, data, protocol))
    assert loaded.keys() == data.keys()
    for key in ("float32", "fortran", "int64", "bool", "strings"):
        assert loaded[key].dtype == data[key].dtype and np.array_equal(loaded[key], data[key])
    assert np.array_equal(loaded["objects"][0], np.zeros(2)) and loaded["objects"][1] == "x"
    for key in ("scalar", "int_scalar", "nested", "set", "frozen", "ordered", "complex", "none"):
        assert loaded[key] == data[key], key
    assert type(loaded["ordered"]) is collections.OrderedDict
    assert loaded["bytearray"] == bytearray(b"ab")


@pytest.mark.parametrize("protocol", [0, 2, 4, 5])
@pytest.mark.parametrize("fmt", ["csr", "csc", "coo"])
def test_scipy_sparse_matrices_round_trip(tmp_path: Path, protocol: int, fmt: str) -> None:
    dense = np.array([[0.0, 1.5, 0.0], [2.0, 0.0, -3.0]])
    matrix = getattr(scipy.sparse, f"{fmt}_matrix")(dense)
    loaded = load_pickle(_write(tmp_path, {"m": matrix}, protocol))["m"]
    assert scipy.sparse.issparse(loaded) and loaded.format == fmt
    assert np.array_equal(loaded.toarray(), dense)


class _Exploit:
    def __init__(self, marker: Path) -> None:
        self.marker = marker

    def __reduce__(self) -> tuple:
        return (os.system, (f"touch {self.marker}",))


@pytest.mark.parametrize("protocol", [0, 2, 5])
def test_os_system_is_refused_naming_file_and_global(tmp_path: Path, protocol: int) -> None:
    marker = tmp_path / "pwned"
    path = _write(tmp_path, [np.zeros(3), _Exploit(marker)], protocol, "evil.pkl")
    with pytest.raises(UnsafePickleError) as err:
        load_pickle(path)
    message = str(err.value)
    assert str(path) in message and "'posix.system'" in message
    assert isinstance(err.value, ValueError)
    assert not marker.exists()


@pytest.mark.parametrize(
    ("payload", "forbidden"),
    [
        (b"cbuiltins\neval\n(S'1+1'\ntR.", "builtins.eval"),
        (b"c__builtin__\ngetattr\n(c__builtin__\nobject\nS'mro'\ntR.", "builtins.getattr"),
        (b"csubprocess\nPopen\n(S'ls'\ntR.", "subprocess.Popen"),
        (b"cnumpy\nload\n(S'x.npy'\ntR.", "numpy.load"),
        (b"cscipy.sparse\nload_npz\n(S'x.npz'\ntR.", "scipy.sparse.load_npz"),
        # copyreg._reconstructor on a non-object base would call base.__new__/__init__
        (b"ccopy_reg\n_reconstructor\n(c__builtin__\nset\nc__builtin__\nlist\n(lp0\nI1\natR.",
         "copyreg._reconstructor"),
    ],
)  # fmt: skip
def test_other_globals_are_refused(tmp_path: Path, payload: bytes, forbidden: str) -> None:
    path = tmp_path / "crafted.pkl"
    path.write_bytes(payload)
    with pytest.raises(UnsafePickleError, match=rf"crafted\.pkl: .*'{forbidden}"):
        load_pickle(path)


def _chumpy_pickle(protocol: int) -> bytes:
    """A pickle of {"v": Ch} where Ch is a throwaway class registered as ``chumpy.ch.Ch``."""

    class Ch:
        def __init__(self, x: np.ndarray) -> None:
            self.x = x
            self._dirty_vars: set[str] = set()

    Ch.__module__, Ch.__qualname__ = "chumpy.ch", "Ch"
    package, module = types.ModuleType("chumpy"), types.ModuleType("chumpy.ch")
    module.Ch, package.ch = Ch, module
    sys.modules["chumpy"], sys.modules["chumpy.ch"] = package, module
    try:
        return pickle.dumps({"v": Ch(np.arange(3.0))}, protocol=protocol)
    finally:
        del sys.modules["chumpy"], sys.modules["chumpy.ch"]


@pytest.mark.parametrize("protocol", [0, 2, 4])
def test_stand_ins_are_opt_in(tmp_path: Path, protocol: int) -> None:
    path = tmp_path / "model.pkl"
    path.write_bytes(_chumpy_pickle(protocol))
    with pytest.raises(UnsafePickleError, match=r"model\.pkl: .*'chumpy\.ch\.Ch'"):
        load_pickle(path)
    loaded = load_pickle(path, stand_ins=CHUMPY_STAND_INS)
    assert isinstance(loaded["v"], np.ndarray) and np.array_equal(loaded["v"], np.arange(3.0))


def test_a_custom_stand_in_resolves_to_its_value(tmp_path: Path) -> None:
    class Total(StandIn):
        def resolve(self) -> float:
            return float(sum(self._state["x"]))

    path = tmp_path / "model.pkl"
    path.write_bytes(_chumpy_pickle(2))
    assert load_pickle(path, stand_ins={"chumpy.ch.Ch": Total}) == {"v": 3.0}
    with pytest.raises(TypeError, match=r"stand_ins\['chumpy\.ch\.Ch'\]: expected a StandIn"):
        load_pickle(path, stand_ins={"chumpy.ch.Ch": dict})  # type: ignore[dict-item]


def test_missing_and_corrupt_files_are_named(tmp_path: Path) -> None:
    with pytest.raises(FileNotFoundError, match=r"pickle file not found: .*absent\.pkl"):
        load_pickle(tmp_path / "absent.pkl")
    path = tmp_path / "corrupt.pkl"
    path.write_bytes(pickle.dumps({"a": np.zeros(100)}, protocol=2)[:50])
    with pytest.raises(ValueError, match=r"corrupt\.pkl: not a readable pickle"):
        load_pickle(path)
