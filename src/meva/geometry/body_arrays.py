"""The SMPL-format arrays a body model is made of, validated once, whatever their source.

Both sources (the procedural built-in body and a user's SMPL file) produce a :class:`BodyArrays`;
:class:`meva.geometry.body.BodyModel` turns it into torch buffers. Layout (SMPL's):

- ``v_template`` (V, 3): rest-pose (T-pose) vertices, metres, +Y up, facing +Z, +X to the left;
- ``shapedirs`` (V, 3, 10): shape directions, ``v_shaped = v_template + shapedirs @ betas``;
- ``posedirs`` (V, 3, 207) or ``None`` (all zero): pose-corrective directions over the pose
  feature ``(R_j - I)`` of joints 1..23, each 3×3 matrix flattened row-major;
- ``J_regressor`` (24, V): rest joints ``J = J_regressor @ v_shaped``;
- ``weights`` (V, 24): linear-blend skinning weights, rows sum to 1;
- ``parents``: SMPL's kinematic tree (:data:`meva.geometry.joints.SMPL_PARENTS`);
- ``faces`` (F, 3): triangle vertex indices, counter-clockwise seen from outside;
- ``J_regressor_h36m`` (17, V) or ``None``: the community's Human3.6M joint regressor.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from meva.geometry.joints import SMPL_PARENTS

NUM_JOINTS = 24
NUM_BETAS = 10
NUM_POSE_FEATURES = 9 * (NUM_JOINTS - 1)
NUM_H36M_JOINTS = 17


def _check(array: object, shape: tuple[int | None, ...], key: str, source: str) -> np.ndarray:
    """Return ``array`` as float64 after checking its shape (None = any size) and finiteness."""
    if not isinstance(array, np.ndarray):
        raise TypeError(f"{source}: {key} must be a numpy array, got {type(array).__name__}")
    want = "(" + ", ".join("N" if s is None else str(s) for s in shape) + ")"
    if array.ndim != len(shape) or any(
        s is not None and s != a for s, a in zip(shape, array.shape, strict=True)
    ):
        raise ValueError(f"{source}: {key} must have shape {want}, got {array.shape}")
    if not np.issubdtype(array.dtype, np.number):
        raise TypeError(f"{source}: {key} must be numeric, got dtype {array.dtype}")
    out = array.astype(np.float64)
    if not np.isfinite(out).all():
        raise ValueError(f"{source}: {key} contains NaN or infinite values")
    return out


@dataclass(frozen=True)
class BodyArrays:
    """SMPL-format body arrays (see the module docstring); ``source`` names where they came from.

    Construction validates every shape against ``V = v_template.shape[0]`` and raises a
    ValueError/TypeError naming ``source`` and the offending key.
    """

    v_template: np.ndarray
    shapedirs: np.ndarray
    posedirs: np.ndarray | None
    J_regressor: np.ndarray
    weights: np.ndarray
    parents: tuple[int, ...]
    faces: np.ndarray
    source: str
    J_regressor_h36m: np.ndarray | None = None

    def __post_init__(self) -> None:
        src = self.source
        v_template = _check(self.v_template, (None, 3), "v_template", src)
        V = v_template.shape[0]
        fields = {
            "v_template": v_template,
            "shapedirs": _check(self.shapedirs, (V, 3, NUM_BETAS), "shapedirs", src),
            "J_regressor": _check(self.J_regressor, (NUM_JOINTS, V), "J_regressor", src),
            "weights": _check(self.weights, (V, NUM_JOINTS), "weights", src),
        }
        if self.posedirs is not None:
            fields["posedirs"] = _check(self.posedirs, (V, 3, NUM_POSE_FEATURES), "posedirs", src)
        if self.J_regressor_h36m is not None:
            fields["J_regressor_h36m"] = _check(
                self.J_regressor_h36m, (NUM_H36M_JOINTS, V), "J_regressor_h36m", src
            )
        if not np.allclose(fields["weights"].sum(axis=1), 1.0, atol=1e-4):
            worst = np.abs(fields["weights"].sum(axis=1) - 1.0).max()
            raise ValueError(f"{src}: weights rows must sum to 1 (worst deviation {worst:.3g})")
        if tuple(int(p) for p in self.parents) != SMPL_PARENTS:
            raise ValueError(
                f"{src}: parents must be SMPL's 24-joint tree {SMPL_PARENTS}, "
                f"got {tuple(self.parents)}"
            )
        faces = np.asarray(self.faces)
        if faces.ndim != 2 or faces.shape[1] != 3 or not np.issubdtype(faces.dtype, np.integer):
            raise ValueError(f"{src}: faces must be an integer (F, 3) array, got {faces.shape}")
        if faces.size and (faces.min() < 0 or faces.max() >= V):
            raise ValueError(f"{src}: faces index vertices outside [0, {V})")
        fields["faces"] = faces.astype(np.int64)
        for key, value in fields.items():
            object.__setattr__(self, key, value)
        object.__setattr__(self, "parents", SMPL_PARENTS)

    @property
    def num_vertices(self) -> int:
        """Number of vertices V."""
        return int(self.v_template.shape[0])
