"""The SMPL-format body model: one linear-blend-skinning (LBS) implementation for every source.

``BodyModel.builtin()`` is the procedurally generated body (:mod:`meva.geometry.builtin_body`),
``BodyModel.from_file(path)`` an official SMPL model (:mod:`meva.geometry.smpl_file`). Both run
the same code:

1. shape: ``v_shaped = v_template + shapedirs @ betas``; rest joints
   ``J = J_regressor @ v_shaped`` (precomputed as ``J_template + J_shapedirs @ betas``);
2. pose correctives: ``v_posed = v_shaped + posedirs @ (R_j − I)_{j=1..23}`` (skipped when the
   model has none, as the built-in body);
3. forward kinematics down SMPL's tree: ``G_j = G_parent(j) · [R_j | J_j − J_parent(j)]``;
4. skinning: ``v = Σ_j w_vj · G_j · [I | −J_j] · v_posed``; then ``transl`` is added to every
   vertex and joint (SMPL's ``transl``).

Conventions: metres; column vectors; the rest pose is SMPL's T-pose facing +Z with +Y up and +X
towards the body's left. ``pose`` is either axis-angle (..., 24, 3) or rotation matrices
(..., 24, 3, 3), told apart by the trailing shape: a trailing (24, 3) is axis-angle, a trailing
(24, 3, 3) is matrices (matrices are assumed orthonormal, not re-checked). ``betas`` is
(..., 10) and ``transl`` (..., 3); ``None`` means zeros. Leading shapes broadcast against each
other (e.g. ``betas`` (B, 1, 10) with ``pose`` (B, T, 24, 3)). Inputs must have the model's
dtype (float32 by default; ``model.double()`` for float64). Everything is differentiable.

Joint sets: SMPL-24 (:meth:`BodyModel.joints`), common-14 (:meth:`BodyModel.common14`) and, with
an H36M regressor file, H36M-17 (:meth:`BodyModel.h36m17`).
"""

from __future__ import annotations

from pathlib import Path
from typing import NamedTuple

import numpy as np
import torch
from torch import nn

from meva.geometry.body_arrays import NUM_BETAS, NUM_JOINTS, BodyArrays
from meva.geometry.builtin_body import builtin_arrays
from meva.geometry.joints import COMMON14_FROM_SMPL24, H36M17_TO_COMMON14
from meva.geometry.rotations import aa_to_rotmat
from meva.geometry.smpl_file import read_smpl_arrays

__all__ = ["COMMON14_SOURCES", "HEAD_JOINT", "BodyModel", "BodyOutput", "build_body_model"]

HEAD_JOINT = 15
_HEADTOP_SLOT = NUM_JOINTS  # index of the head top after the 24 joints in the extended set

# Common-14 from SMPL-24 plus the head top (index 24): the SMPL joints of COMMON14_FROM_SMPL24,
# rhip/lhip = SMPL's hip joints 2/1 (the hip joint centres, where H36M's regressor puts its
# hips), neck = SMPL's neck joint 12 (base of the neck, H36M's thorax), headtop = the body's
# head-top point (see BodyModel.common14).
COMMON14_SOURCES: tuple[int, ...] = tuple(
    {**COMMON14_FROM_SMPL24, 2: 2, 3: 1, 12: 12, 13: _HEADTOP_SLOT}[i] for i in range(14)
)


class _Kinematics(NamedTuple):
    """Intermediate FK results: posed joints (no transl), per-level global rotations, rest joints
    and the checked inputs."""

    joints: torch.Tensor
    rot_levels: list[torch.Tensor]
    rest: torch.Tensor
    betas: torch.Tensor | None
    transl: torch.Tensor | None


class BodyOutput(NamedTuple):
    """Posed body: ``vertices`` (..., V, 3) and SMPL-24 ``joints`` (..., 24, 3), metres."""

    vertices: torch.Tensor
    joints: torch.Tensor


_Selector = slice | list[int]


def _selector(indices: list[int]) -> _Selector:
    """A slice when ``indices`` is a run (or one index repeated: a broadcasting slice), else them.

    Slices index without copying, which matters in the forward-kinematics loop.
    """
    if all(i == indices[0] for i in indices):
        return slice(indices[0], indices[0] + 1)
    if indices == list(range(indices[0], indices[0] + len(indices))):
        return slice(indices[0], indices[0] + len(indices))
    return indices


def _tree_levels(parents: tuple[int, ...]) -> list[tuple[list[int], _Selector, _Selector]]:
    """Joints grouped by tree depth: (joints, their selector, their parents' selector).

    The parents' selector indexes the previous level's results.
    """
    depth = [0] * len(parents)
    for j, p in enumerate(parents):
        depth[j] = 0 if p < 0 else depth[p] + 1
    levels: list[tuple[list[int], _Selector, _Selector]] = []
    for d in range(max(depth) + 1):
        joints = [j for j in range(len(parents)) if depth[j] == d]
        previous = levels[-1][0] if levels else []
        parent_pos = [previous.index(parents[j]) for j in joints] if d else [0]
        levels.append((joints, _selector(joints), _selector(parent_pos)))
    return levels


def _head_top_vertex(arrays: BodyArrays) -> int:
    """The rest-pose vertex with the largest y among those skinned mostly to the head joint."""
    head = np.flatnonzero(arrays.weights.argmax(axis=1) == HEAD_JOINT)
    if head.size == 0:
        raise ValueError(f"{arrays.source}: no vertex is skinned mainly to the head joint")
    return int(head[np.argmax(arrays.v_template[head, 1])])


class BodyModel(nn.Module):
    """SMPL-format LBS body model (see the module docstring).

    Its arrays are float32 buffers that follow ``.to()``/``.double()``, but are not persistent:
    they are derived from the source (built-in design or model file), so a checkpoint of a
    module that holds a body does not carry them.
    """

    def __init__(self, arrays: BodyArrays) -> None:
        super().__init__()
        self._source = arrays.source
        self._parents = tuple(arrays.parents)
        V = arrays.num_vertices
        f32 = torch.float32

        def buffer(name: str, value: np.ndarray | None, dtype: torch.dtype = f32) -> None:
            tensor = (
                None if value is None else torch.as_tensor(np.ascontiguousarray(value), dtype=dtype)
            )
            self.register_buffer(name, tensor, persistent=False)

        shapedirs = arrays.shapedirs.reshape(V * 3, NUM_BETAS)
        j_shapedirs = np.einsum("jv,vcb->jcb", arrays.J_regressor, arrays.shapedirs)
        buffer("v_template", arrays.v_template)
        buffer("shapedirs", shapedirs)
        buffer("J_regressor", arrays.J_regressor)
        buffer("J_template", arrays.J_regressor @ arrays.v_template)
        buffer("J_shapedirs", j_shapedirs.reshape(NUM_JOINTS * 3, NUM_BETAS))
        buffer("weights", arrays.weights)
        buffer("faces_buffer", arrays.faces, torch.long)
        has_posedirs = arrays.posedirs is not None and bool(np.any(arrays.posedirs))
        buffer("posedirs", arrays.posedirs.reshape(V * 3, -1).T if has_posedirs else None)
        buffer("J_regressor_h36m", arrays.J_regressor_h36m)
        self._headtop_vertex = _head_top_vertex(arrays)
        buffer("headtop_template", arrays.v_template[self._headtop_vertex])
        buffer("headtop_shapedirs", arrays.shapedirs[self._headtop_vertex])
        parent_index = [max(p, 0) for p in self._parents]
        buffer("_parent_index", np.asarray(parent_index), torch.long)
        buffer("_root_mask", np.asarray([0.0 if p < 0 else 1.0 for p in self._parents])[:, None])
        self._levels = _tree_levels(self._parents)
        order = [j for joints, _, _ in self._levels for j in joints]
        self._level_order_is_identity = order == list(range(NUM_JOINTS))
        self._level_position = {
            j: (level, joints.index(j))
            for level, (joints, _, _) in enumerate(self._levels)
            for j in joints
        }
        buffer("_inverse_order", np.argsort(order), torch.long)
        buffer("_identity", np.eye(3))

    # ----------------------------------------------------------------- constructors

    @classmethod
    def builtin(cls) -> BodyModel:
        """The procedurally generated body (deterministic, no data file)."""
        return cls(builtin_arrays())

    @classmethod
    def from_file(
        cls, path: str | Path, h36m_regressor_path: str | Path | None = None
    ) -> BodyModel:
        """An official SMPL model (``.pkl`` as distributed, or ``.npz``), optionally with
        ``J_regressor_h36m.npy`` for H36M-17 and the community's common-14."""
        return cls(read_smpl_arrays(path, h36m_regressor_path))

    # ----------------------------------------------------------------- properties

    @property
    def faces(self) -> torch.Tensor:
        """Triangles (F, 3), long, counter-clockwise seen from outside."""
        return self.faces_buffer

    @property
    def parents(self) -> tuple[int, ...]:
        """SMPL's kinematic tree: parent index per joint, −1 for the pelvis."""
        return self._parents

    @property
    def num_vertices(self) -> int:
        """Number of mesh vertices V."""
        return int(self.v_template.shape[0])

    @property
    def num_betas(self) -> int:
        """Number of shape coefficients (10)."""
        return NUM_BETAS

    @property
    def source(self) -> str:
        """Where the arrays came from: ``builtin`` or the model file's path."""
        return self._source

    @property
    def has_h36m_regressor(self) -> bool:
        """Whether an H36M-17 joint regressor was loaded."""
        return self.J_regressor_h36m is not None

    @property
    def has_posedirs(self) -> bool:
        """Whether the model has pose-corrective shapes (False for the built-in body)."""
        return self.posedirs is not None

    @property
    def headtop_vertex(self) -> int:
        """The vertex whose rest position defines the head top (see :meth:`common14`)."""
        return self._headtop_vertex

    def extra_repr(self) -> str:
        return (
            f"source={self._source!r}, vertices={self.num_vertices}, "
            f"posedirs={self.has_posedirs}, h36m_regressor={self.has_h36m_regressor}"
        )

    # ----------------------------------------------------------------- input checks

    def _check_tensor(self, x: object, name: str) -> torch.Tensor:
        if not isinstance(x, torch.Tensor):
            raise TypeError(f"{name}: expected a torch.Tensor, got {type(x).__name__}")
        if x.dtype != self.v_template.dtype:
            raise TypeError(
                f"{name}: dtype {x.dtype} does not match the body model's "
                f"{self.v_template.dtype} (convert the input, or the model with .double()/.float())"
            )
        if not bool(torch.isfinite(x).all()):
            raise ValueError(f"{name}: contains NaN or infinite values")
        return x

    def _rotmats(self, pose: object) -> torch.Tensor:
        """Rotation matrices (..., 24, 3, 3) from axis-angle or matrix ``pose`` (checked)."""
        if not isinstance(pose, torch.Tensor):
            raise TypeError(f"pose: expected a torch.Tensor, got {type(pose).__name__}")
        shape = tuple(pose.shape)
        if shape[-2:] == (NUM_JOINTS, 3):
            return aa_to_rotmat(self._check_tensor(pose, "pose"))
        if shape[-3:] == (NUM_JOINTS, 3, 3):
            return self._check_tensor(pose, "pose")
        raise ValueError(
            f"pose: expected axis-angle (..., 24, 3) or rotation matrices (..., 24, 3, 3), "
            f"got {shape}"
        )

    def _optional(self, x: torch.Tensor | None, size: int, name: str) -> torch.Tensor | None:
        if x is None:
            return None
        x = self._check_tensor(x, name)
        if x.dim() < 1 or x.shape[-1] != size:
            raise ValueError(f"{name}: expected shape (..., {size}), got {tuple(x.shape)}")
        return x

    def _inputs(
        self, pose: torch.Tensor, betas: torch.Tensor | None, transl: torch.Tensor | None
    ) -> tuple[torch.Tensor, torch.Tensor | None, torch.Tensor | None, torch.Size]:
        """Checked rotation matrices, betas, transl and their broadcast leading shape."""
        rotmats = self._rotmats(pose)
        betas = self._optional(betas, NUM_BETAS, "betas")
        transl = self._optional(transl, 3, "transl")
        leads = {"pose": rotmats.shape[:-3]}
        if betas is not None:
            leads["betas"] = betas.shape[:-1]
        if transl is not None:
            leads["transl"] = transl.shape[:-1]
        try:
            lead = torch.broadcast_shapes(*leads.values())
        except RuntimeError as err:
            shapes = ", ".join(f"{k} {tuple(v)}" for k, v in leads.items())
            raise ValueError(f"leading shapes do not broadcast: {shapes}") from err
        return rotmats, betas, transl, lead

    # ----------------------------------------------------------------- shape

    def rest_joints(self, betas: torch.Tensor | None = None) -> torch.Tensor:
        """Rest-pose joints (..., 24, 3) = J_regressor @ v_shaped, for ``betas`` (..., 10)."""
        betas = self._optional(betas, NUM_BETAS, "betas")
        if betas is None:
            return self.J_template
        return self.J_template + (betas @ self.J_shapedirs.T).unflatten(-1, (NUM_JOINTS, 3))

    def rest_vertices(self, betas: torch.Tensor | None = None) -> torch.Tensor:
        """Shaped rest-pose vertices (..., V, 3) for ``betas`` (..., 10)."""
        betas = self._optional(betas, NUM_BETAS, "betas")
        if betas is None:
            return self.v_template
        return self.v_template + (betas @ self.shapedirs.T).unflatten(-1, (self.num_vertices, 3))

    def height(self, betas: torch.Tensor | None = None) -> torch.Tensor:
        """Standing height (...,): highest minus lowest rest-pose vertex (head top to sole)."""
        y = self.rest_vertices(betas)[..., 1]
        return y.amax(dim=-1) - y.amin(dim=-1)

    def _rest_headtop(self, betas: torch.Tensor | None) -> torch.Tensor:
        if betas is None:
            return self.headtop_template
        return self.headtop_template + betas @ self.headtop_shapedirs.T

    # ----------------------------------------------------------------- kinematics

    def _forward_kinematics(
        self, rotmats: torch.Tensor, rest_joints: torch.Tensor, lead: torch.Size
    ) -> tuple[list[torch.Tensor], torch.Tensor]:
        """Global rotations per tree level and joint positions (*lead, 24, 3).

        The joints of one tree depth are processed together (9 levels rather than 24 joints),
        selected by slices where the tree allows, so the loop copies little. The rotations stay
        split by level (:meth:`_global_rotations` joins them) because the joints-only path
        never needs them joined.
        """
        offsets = rest_joints - rest_joints[..., self._parent_index, :] * self._root_mask
        offsets = offsets.expand(*lead, NUM_JOINTS, 3)
        rotmats = rotmats.expand(*lead, NUM_JOINTS, 3, 3)
        _, root, _ = self._levels[0]
        rot_levels = [rotmats[..., root, :, :]]
        pos_levels = [offsets[..., root, :]]
        for _, joints, parents in self._levels[1:]:
            parent_rot = rot_levels[-1][..., parents, :, :]
            parent_pos = pos_levels[-1][..., parents, :]
            rot_levels.append(parent_rot @ rotmats[..., joints, :, :])
            local = (parent_rot @ offsets[..., joints, :].unsqueeze(-1)).squeeze(-1)
            pos_levels.append(parent_pos + local)
        positions = torch.cat(pos_levels, dim=-2)
        if not self._level_order_is_identity:
            positions = positions[..., self._inverse_order, :]
        return rot_levels, positions

    def _global_rotations(self, rot_levels: list[torch.Tensor]) -> torch.Tensor:
        """All global rotations (*lead, 24, 3, 3) in joint order from the per-level ones."""
        rotations = torch.cat(rot_levels, dim=-3)
        if self._level_order_is_identity:
            return rotations
        return rotations[..., self._inverse_order, :, :]

    def _global_rotation(self, rot_levels: list[torch.Tensor], joint: int) -> torch.Tensor:
        """The global rotation (*lead, 3, 3) of one joint."""
        level, position = self._level_position[joint]
        return rot_levels[level][..., position, :, :]

    def _posed_joints(
        self, pose: torch.Tensor, betas: torch.Tensor | None, transl: torch.Tensor | None
    ) -> _Kinematics:
        """Forward kinematics of checked inputs, without transl and without skinning."""
        rotmats, betas, transl, lead = self._inputs(pose, betas, transl)
        rest = self.rest_joints(betas)
        rot_levels, joints = self._forward_kinematics(rotmats, rest, lead)
        return _Kinematics(joints, rot_levels, rest, betas, transl)

    def forward(
        self,
        pose: torch.Tensor,
        betas: torch.Tensor | None = None,
        transl: torch.Tensor | None = None,
    ) -> BodyOutput:
        """Posed vertices (..., V, 3) and joints (..., 24, 3) (see the module docstring)."""
        rotmats, betas, transl, lead = self._inputs(pose, betas, transl)
        v_shaped = self.rest_vertices(betas)
        rest = self.rest_joints(betas)
        if self.posedirs is not None:
            feature = (rotmats[..., 1:, :, :] - self._identity).flatten(-3)
            v_shaped = v_shaped + (feature @ self.posedirs).unflatten(-1, (self.num_vertices, 3))
        rot_levels, joints = self._forward_kinematics(rotmats, rest, lead)
        global_rot = self._global_rotations(rot_levels)
        translation = joints - (global_rot @ rest.unsqueeze(-1)).squeeze(-1)
        transforms = torch.cat([global_rot.flatten(-2), translation], dim=-1)  # (..., 24, 12)
        blended = self.weights @ transforms  # (..., V, 12)
        rot = blended[..., :9].unflatten(-1, (3, 3))
        vertices = (rot @ v_shaped.unsqueeze(-1)).squeeze(-1) + blended[..., 9:]
        if transl is not None:
            vertices = vertices + transl.unsqueeze(-2)
            joints = joints + transl.unsqueeze(-2)
        return BodyOutput(vertices=vertices, joints=joints)

    def joints(
        self,
        pose: torch.Tensor,
        betas: torch.Tensor | None = None,
        transl: torch.Tensor | None = None,
    ) -> torch.Tensor:
        """SMPL-24 joints (..., 24, 3) only: rest joints from the shape, then FK (no skinning)."""
        kin = self._posed_joints(pose, betas, transl)
        return kin.joints if kin.transl is None else kin.joints + kin.transl.unsqueeze(-2)

    def common14(
        self,
        pose: torch.Tensor,
        betas: torch.Tensor | None = None,
        transl: torch.Tensor | None = None,
    ) -> torch.Tensor:
        """Common-14 joints (..., 14, 3) in :data:`~meva.geometry.joints.COMMON14_NAMES` order.

        With an H36M regressor: ``J_regressor_h36m @ vertices``, then ``H36M17_TO_COMMON14``
        (the community's definition). Without one (the built-in body, or SMPL without the file)
        the joints come from the body itself, without skinning the mesh: the SMPL joints of
        ``COMMON14_FROM_SMPL24``; rhip/lhip = SMPL hip joints 2/1; neck = SMPL neck joint 12;
        headtop = the rest position of :attr:`headtop_vertex` (the highest rest vertex skinned
        mainly to the head; shape-dependent) carried rigidly by the head joint 15.
        """
        if self.J_regressor_h36m is not None:
            return self.h36m17(pose, betas, transl)[..., list(H36M17_TO_COMMON14), :]
        kin = self._posed_joints(pose, betas, transl)
        local = self._rest_headtop(kin.betas) - kin.rest[..., HEAD_JOINT, :]
        head_rot = self._global_rotation(kin.rot_levels, HEAD_JOINT)
        headtop = kin.joints[..., HEAD_JOINT, :] + (head_rot @ local.unsqueeze(-1)).squeeze(-1)
        extended = torch.cat([kin.joints, headtop.unsqueeze(-2)], dim=-2)
        out = extended[..., list(COMMON14_SOURCES), :]
        return out if kin.transl is None else out + kin.transl.unsqueeze(-2)

    def h36m17(
        self,
        pose: torch.Tensor,
        betas: torch.Tensor | None = None,
        transl: torch.Tensor | None = None,
    ) -> torch.Tensor:
        """H36M-17 joints (..., 17, 3) = ``J_regressor_h36m @ vertices`` (needs the file)."""
        if self.J_regressor_h36m is None:
            raise ValueError(
                f"h36m17: the body model ({self._source}) has no H36M joint regressor; load it "
                "with BodyModel.from_file(path, h36m_regressor_path='J_regressor_h36m.npy')"
            )
        vertices = self.forward(pose, betas, transl).vertices
        return self.J_regressor_h36m @ vertices


def build_body_model(
    source: str,
    model_path: str | Path | None = None,
    h36m_regressor_path: str | Path | None = None,
) -> BodyModel:
    """The body a config asks for (``conf/body/*.yaml``): ``source`` is ``builtin`` or ``file``.

    ``model_path`` (required for ``file``) is an SMPL ``.pkl``/``.npz``; ``h36m_regressor_path``
    an optional ``J_regressor_h36m.npy``. The built-in body takes no files.
    """
    if source == "builtin":
        if model_path is not None or h36m_regressor_path is not None:
            raise ValueError(
                "body.source=builtin takes no files: set body.model_path and "
                "body.h36m_regressor_path to null, or use body=smpl"
            )
        return BodyModel.builtin()
    if source == "file":
        if model_path is None:
            raise ValueError("body.model_path: required when body.source=file (an SMPL .pkl/.npz)")
        return BodyModel.from_file(model_path, h36m_regressor_path)
    raise ValueError(f"body.source: expected 'builtin' or 'file', got {source!r}")
