"""Read an official SMPL model file (``.pkl`` as distributed, or ``.npz``) into BodyArrays.

The ``.pkl`` files are Python 2 pickles holding chumpy objects (``v_template``, ``shapedirs``)
and a ``scipy.sparse`` ``J_regressor``; they are read with :func:`meva.safe_pickle.load_pickle`,
which executes no code and needs no chumpy (``chumpy.ch.Ch`` is mapped to the array it holds).
An ``.npz`` must hold the same keys as plain arrays (read with ``allow_pickle=False``).

Keys used: ``v_template`` (V, 3), ``shapedirs`` (V, 3, ≥10; the first 10 are kept),
``posedirs`` (V, 3, 207), ``J_regressor`` (24, V), ``weights`` (V, 24), ``kintree_table``
(2, 24; row 0 holds the parents, the root's as −1 or 2³²−1), ``f`` (F, 3). Other keys
(``J``, ``bs_style``, ``vert_sym_idxs``, …) are ignored. The optional ``J_regressor_h36m.npy``
is a (17, V) array.
"""

from __future__ import annotations

import logging
from pathlib import Path

import numpy as np
import scipy.sparse

from meva.geometry.body_arrays import NUM_BETAS, NUM_H36M_JOINTS, NUM_JOINTS, BodyArrays
from meva.safe_pickle import CHUMPY_STAND_INS, load_pickle

log = logging.getLogger(__name__)

REQUIRED_KEYS = ("v_template", "shapedirs", "posedirs", "J_regressor", "weights",
                 "kintree_table", "f")  # fmt: skip


def _as_array(value: object, key: str, path: Path) -> np.ndarray:
    """A dense numpy array from an ndarray or a scipy.sparse matrix; anything else is an error."""
    if scipy.sparse.issparse(value):
        return np.asarray(value.toarray())
    if isinstance(value, np.ndarray):
        return value
    raise TypeError(f"{path}: {key} must be an array, got {type(value).__name__}")


def _read_mapping(path: Path) -> dict[str, object]:
    """The key → value mapping of a .pkl (restricted unpickler) or .npz (no pickle) file."""
    suffix = path.suffix.lower()
    if suffix == ".pkl":
        data = load_pickle(path, stand_ins=CHUMPY_STAND_INS)
        if not isinstance(data, dict):
            raise ValueError(f"{path}: expected a dict of SMPL arrays, got {type(data).__name__}")
        return {str(k): v for k, v in data.items()}
    if suffix == ".npz":
        try:
            with np.load(path, allow_pickle=False) as npz:
                return {k: npz[k] for k in npz.files}
        except ValueError as err:
            raise ValueError(f"{path}: not a plain-array .npz ({err})") from err
    raise ValueError(f"{path}: expected an SMPL model file ending in .pkl or .npz")


def _parents(kintree_table: np.ndarray, path: Path) -> tuple[int, ...]:
    """Parents from SMPL's ``kintree_table`` (2, 24): row 0, with the root's entry mapped to −1."""
    table = np.asarray(kintree_table)
    if table.shape != (2, NUM_JOINTS):
        raise ValueError(f"{path}: kintree_table must have shape (2, 24), got {table.shape}")
    parents = table[0].astype(np.int64)
    root = (parents < 0) | (parents >= NUM_JOINTS)
    parents[root] = -1
    return tuple(int(p) for p in parents)


def read_h36m_regressor(path: str | Path) -> np.ndarray:
    """Read ``J_regressor_h36m.npy``: a (17, V) array (checked against V by BodyArrays)."""
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"H36M joint regressor file not found: {path}")
    try:
        regressor = np.load(path, allow_pickle=False)
    except ValueError as err:
        raise ValueError(f"{path}: not a plain .npy array ({err})") from err
    if regressor.ndim != 2 or regressor.shape[0] != NUM_H36M_JOINTS:
        raise ValueError(f"{path}: expected a (17, V) H36M regressor, got {regressor.shape}")
    return regressor


def read_smpl_arrays(path: str | Path, h36m_regressor_path: str | Path | None = None) -> BodyArrays:
    """Read an SMPL model file (and optionally the H36M regressor) into validated BodyArrays.

    Raises FileNotFoundError for a missing file and ValueError/TypeError naming the file and the
    key for missing keys or wrong shapes.
    """
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"SMPL model file not found: {path}")
    data = _read_mapping(path)
    missing = [k for k in REQUIRED_KEYS if k not in data]
    if missing:
        raise ValueError(f"{path}: missing SMPL keys {missing} (has {sorted(data)})")
    arrays = {k: _as_array(data[k], k, path) for k in REQUIRED_KEYS}
    shapedirs = arrays["shapedirs"]
    if shapedirs.ndim != 3 or shapedirs.shape[-1] < NUM_BETAS:
        raise ValueError(
            f"{path}: shapedirs must have shape (V, 3, ≥{NUM_BETAS}), got {shapedirs.shape}"
        )
    if shapedirs.shape[-1] > NUM_BETAS:
        log.info("%s: using the first %d of %d shape directions", path, NUM_BETAS,
                 shapedirs.shape[-1])  # fmt: skip
    posedirs = arrays["posedirs"]
    if posedirs.ndim == 2:  # some conversions store (V·3, 207)
        posedirs = posedirs.reshape(-1, 3, posedirs.shape[-1])
    h36m = None
    if h36m_regressor_path is not None:
        h36m = read_h36m_regressor(h36m_regressor_path)
        num_vertices = arrays["v_template"].shape[0]
        if h36m.shape[1] != num_vertices:
            raise ValueError(
                f"{h36m_regressor_path}: H36M regressor has {h36m.shape[1]} columns, but the "
                f"model {path} has {num_vertices} vertices"
            )
    return BodyArrays(
        v_template=arrays["v_template"],
        shapedirs=shapedirs[..., :NUM_BETAS],
        posedirs=posedirs,
        J_regressor=arrays["J_regressor"],
        weights=arrays["weights"],
        parents=_parents(arrays["kintree_table"], path),
        faces=arrays["f"].astype(np.int64) if arrays["f"].dtype.kind in "iu" else arrays["f"],
        source=str(path),
        J_regressor_h36m=h36m,
    )
