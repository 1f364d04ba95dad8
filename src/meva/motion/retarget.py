"""BVH skeleton → SMPL-24 clip, through global rotations with a per-joint rest-pose alignment.

Why global rotations: the BVH conventions' rest poses differ from SMPL's (legs ~20° apart, arms
down), so local Euler angles cannot be copied. For each SMPL joint ``j`` driven by BVH joint
``b`` (the last joint of its mapped chain; a chain's dummy joints are composed by forward
kinematics), the SMPL global rotation is ``G_smpl_j(t) = G_bvh_b(t) @ A_j``, where the constant
alignment ``A_j`` maps the SMPL rest pose onto the BVH skeleton's T-pose. That T-pose is the
file's all-zero pose for the CMU conventions; a convention whose all-zero pose is not one (Bandai:
every bone along its joint's local x axis) lists each joint's global frame in it
(``rest_frames``), ``F_b``, and ``A_j = F_b⁻¹ W_j`` where ``W_j``, computed between the two T-poses
in the world frame, is:

- limb joints: the smallest rotation taking the SMPL rest bone direction (``j`` → its nearest
  mapped descendant) onto the BVH one (swing only, so the twist of both T-poses agrees);
- the pelvis and spine3 (branching joints): the rotation between two-vector frames, primary
  axis up the trunk (hips' midpoint → neck; spine3 → neck) and secondary axis across the body
  (right hip → left hip; right shoulder → left shoulder);
- a joint whose SMPL child has no BVH joint (Daz's toes, fingers) uses the BVH joint's own
  End Site or children's mean as the child's stand-in; a SMPL leaf uses its parent's ``W``.

SMPL joints without a BVH joint (``null`` in the map) get the identity local rotation. The local
rotations are then ``G_parent⁻¹ G_j``, converted to axis-angle. Units: the BVH skeleton is scaled
so that its height (ankle → knee → hip along the legs, plus hips → head vertically, in the
T-pose) equals the same measure of the SMPL rest joints, which turns any file unit (cm, inches,
CMU's ASF units, cm/128) into metres of the target body. Root translation: the SMPL hips'
midpoint follows the scaled BVH hips' midpoint; the floor is put at y = 0 by shifting the clip
so the 5th percentile of each frame's lowest foot joint (ankles, toes) stands as high above the
floor as in the target's rest pose (CMU floors are not all at y = 0). Both worlds are +Y up,
+X towards the subject's left (all five conventions of ``skeleton_conventions.json``, the
tables the project carries: daz, mb, max3ds, asf and bandai; :func:`builtin_conventions`).

Calibration frames (a T-pose frame 0 and the converter's blend out of it) are detected as the
leading run of frames whose pose speed — the fastest mapped joint's rotation to the next frame —
exceeds both 1.5 times the clip's median and :data:`CALIBRATION_MIN_SPEED`, within the first
:data:`CALIBRATION_MAX_SECONDS`; ``skip_frames`` overrides the detection, and a convention with
``"calibration_frames": false`` (Bandai's post-processed clips) skips it.
"""

from __future__ import annotations

import hashlib
import json
import logging
import os
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from functools import cache
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from scipy.spatial.transform import Rotation

from meva.documents import read_document
from meva.geometry.joints import SMPL_PARENTS
from meva.motion.bvh import (
    BvhMotion,
    BvhSkeleton,
    bvh_stem,
    decompress_bvh,
    forward_kinematics,
    parse_bvh,
)
from meva.motion.cache import ClipCache
from meva.motion.clip import CANONICAL_FPS, NUM_JOINTS, MotionClip
from meva.motion.resample import resample_clip

if TYPE_CHECKING:
    from meva.geometry.body import BodyModel

log = logging.getLogger(__name__)

__all__ = [
    "BUILTIN_CONVENTIONS_FILE",
    "CALIBRATION_MAX_SECONDS",
    "CALIBRATION_MIN_SPEED",
    "CONVERTER_VERSION",
    "SMPL_MAP_NAMES",
    "Convention",
    "RetargetTarget",
    "builtin_conventions",
    "builtin_target",
    "calibration_frames",
    "cmu_subject",
    "conventions_for",
    "detect_convention",
    "load_bvh",
    "load_conventions",
    "reference_positions",
    "resolve_chains",
    "rest_alignment",
    "retarget",
    "skeleton_height",
    "target_from_body",
]

CONVERTER_VERSION = "bvh-retarget-1"
BUILTIN_CONVENTIONS_FILE = Path(__file__).with_name("skeleton_conventions.json")
CALIBRATION_MIN_SPEED = 600.0  # degrees per second: well above the fastest joint of a walk
CALIBRATION_MAX_SECONDS = 0.1
FLOOR_PERCENTILE = 5.0

# The joint names the mapping file uses, in SMPL order.
SMPL_MAP_NAMES: tuple[str, ...] = (
    "pelvis", "left_hip", "right_hip", "spine1", "left_knee", "right_knee", "spine2",
    "left_ankle", "right_ankle", "spine3", "left_foot", "right_foot", "neck", "left_collar",
    "right_collar", "head", "left_shoulder", "right_shoulder", "left_elbow", "right_elbow",
    "left_wrist", "right_wrist", "left_hand", "right_hand",
)  # fmt: skip

# Branching joints aligned by two-vector frames: joint → ((primary from, primary to),
# (secondary from, secondary to)), each end a tuple of SMPL joints whose mean is taken.
_FRAME_ALIGNED: dict[int, tuple[tuple[tuple[int, ...], tuple[int, ...]], ...]] = {
    0: (((1, 2), (12,)), ((2,), (1,))),
    9: (((9,), (12,)), ((17,), (16,))),
}
_LEGS = ((7, 4, 1), (8, 5, 2))  # ankle, knee, hip per side: the height measure's leg chains
_HEAD = 15
_REQUIRED = (0, 1, 2, 4, 5, 7, 8, _HEAD)
_FEET = (7, 8, 10, 11)  # ankles and toes: the lowest joints of a standing body


@dataclass(frozen=True)
class Convention:
    """One skeleton convention of a mapping file.

    ``chains[j]`` lists the BVH joints composed for SMPL joint ``j`` (empty = no such joint);
    ``root`` and ``required`` come from the ``detect`` rule; ``aliases`` maps a name to the
    alternatives tried when it is absent. ``source`` is the mapping file.
    """

    name: str
    root: str
    required: tuple[str, ...]
    chains: tuple[tuple[str, ...], ...]
    aliases: Mapping[str, tuple[str, ...]]
    source: str
    rest_frames: Mapping[str, tuple[str, str, str]] = field(default_factory=dict)
    calibration_frames: bool = True

    def digest(self) -> str:
        """A content hash of the convention (part of the cache key)."""
        parts: list[object] = [
            self.name, self.root, self.required, self.chains, sorted(self.aliases.items())
        ]  # fmt: skip
        if self.rest_frames:  # absent for the CMU conventions: their digests stay as they were
            parts.append(sorted(self.rest_frames.items()))
        if not self.calibration_frames:
            parts.append("no calibration frames")
        return hashlib.sha256(json.dumps(parts).encode()).hexdigest()[:16]

    def reference_rotations(self, skeleton: BvhSkeleton) -> np.ndarray:
        """(J, 3, 3) global rotation of every BVH joint in the T-pose (``rest_frames``; the
        identity for joints not listed, where the file's all-zero pose is the T-pose)."""
        out = np.broadcast_to(np.eye(3), (len(skeleton.joints), 3, 3)).copy()
        names = skeleton.names
        for name, axes in self.rest_frames.items():
            i = _lookup(names, name, self.aliases)
            if i is not None:
                out[i] = _axes_matrix(axes, f"{self.source}: convention {self.name!r}: {name}")
        return out


def _mapping_hint() -> str:
    return (
        "Pass a mapping file (tried before the built-in conventions): load_bvh(path, "
        "mapping_file='my_map.json') or the config key motion.mapping_file=my_map.json. It is "
        "a JSON object like meva/motion/skeleton_conventions.json: "
        '{"<convention>": {"detect": "root \'<RootName>\' with child \'<Joint>\'", "map": '
        '{"pelvis": "<BvhJoint>", "left_hip": ["<DummyJoint>", "<BvhJoint>"], "spine2": null, '
        "...}}}, one entry per SMPL-24 joint name (a list is composed in order, null = none)."
    )


def load_conventions(mapping_file: str | os.PathLike) -> dict[str, Convention]:
    """Read every convention of a mapping JSON (the layout of ``skeleton_conventions.json``,
    which is also that of the CMU data's ``smpl_joint_map.json``)."""
    path = Path(mapping_file)
    data = read_document(path, "json", missing="no such mapping file")
    listed = data.get("smpl_joints")
    if listed is not None and tuple(listed) != SMPL_MAP_NAMES:
        raise ValueError(
            f"{path}: 'smpl_joints' must list the SMPL-24 names in SMPL order "
            f"{list(SMPL_MAP_NAMES)}"
        )
    out = {}
    for name, entry in data.items():
        if name.startswith("_") or name == "smpl_joints":
            continue
        out[name] = _parse_convention(name, entry, str(path))
    if not out:
        raise ValueError(f"{path}: no conventions found. {_mapping_hint()}")
    return out


def _parse_convention(name: str, entry: object, where: str) -> Convention:
    if not isinstance(entry, dict) or not isinstance(entry.get("map"), dict):
        raise ValueError(f"{where}: convention {name!r} needs a 'map' object. {_mapping_hint()}")
    joint_map = entry["map"]
    missing = [n for n in SMPL_MAP_NAMES if n not in joint_map]
    extra = sorted(set(joint_map) - set(SMPL_MAP_NAMES))
    if missing or extra:
        raise ValueError(
            f"{where}: convention {name!r} map: missing SMPL joints {missing}, unknown keys {extra}"
        )
    chains = []
    for smpl_name in SMPL_MAP_NAMES:
        value = joint_map[smpl_name]
        chain = () if value is None else (value,) if isinstance(value, str) else tuple(value)
        if not all(isinstance(v, str) for v in chain):
            raise ValueError(
                f"{where}: convention {name!r}: {smpl_name} must be a joint name, "
                f"a list of names or null, got {value!r}"
            )
        chains.append(chain)
    if not chains[0]:
        raise ValueError(f"{where}: convention {name!r}: pelvis must map to a BVH joint")
    quoted = re.findall(r"'([^']+)'", str(entry.get("detect", "")))
    root = quoted[0] if quoted else chains[0][0]
    aliases = {k: tuple(v) for k, v in dict(entry.get("aliases", {})).items()}
    frames = {}
    for joint, axes in dict(entry.get("rest_frames", {})).items():
        _axes_matrix(axes, f"{where}: convention {name!r}: rest_frames[{joint!r}]")  # checked
        frames[str(joint)] = tuple(str(a) for a in axes)
    calibration = entry.get("calibration_frames", True)
    if not isinstance(calibration, bool):
        raise ValueError(
            f"{where}: convention {name!r}: calibration_frames must be true or false, got "
            f"{calibration!r}"
        )
    return Convention(
        name, root, tuple(quoted[1:]), tuple(chains), aliases, where, frames, calibration
    )


_AXES = {"x": 0, "y": 1, "z": 2}


def _axes_matrix(axes: object, where: str) -> np.ndarray:
    """The rotation whose columns are the signed world axes ``axes`` (e.g. ``["+y", "-x",
    "+z"]``: local x points along world +Y, local y along -X, local z along +Z)."""
    ok = isinstance(axes, (list, tuple)) and len(axes) == 3
    ok = ok and all(isinstance(a, str) and len(a) == 2 and a[0] in "+-" and a[1] in _AXES
                    for a in axes)  # fmt: skip
    if not ok:
        raise ValueError(
            f"{where}: expected three signed world axes such as ['+y', '-x', '+z'], got {axes!r}"
        )
    matrix = np.zeros((3, 3))
    for column, axis in enumerate(axes):
        matrix[_AXES[axis[1]], column] = 1.0 if axis[0] == "+" else -1.0
    if not np.isclose(np.linalg.det(matrix), 1.0):
        raise ValueError(f"{where}: {list(axes)} is not a right-handed rotation (det != +1)")
    return matrix


@cache
def builtin_conventions() -> dict[str, Convention]:
    """The conventions the project carries (``skeleton_conventions.json``: daz, mb, max3ds, asf
    and bandai); read once per process. Do not modify the returned mapping."""
    return load_conventions(BUILTIN_CONVENTIONS_FILE)


def _lookup(names: Sequence[str], name: str, aliases: Mapping[str, tuple[str, ...]]) -> int | None:
    for candidate in (name, *aliases.get(name, ())):
        if candidate in names:
            return names.index(candidate)
    return None


def _missing(skeleton: BvhSkeleton, convention: Convention) -> list[str]:
    names = skeleton.names
    wanted = [convention.root, *convention.required, *(n for c in convention.chains for n in c)]
    missing = [n for n in dict.fromkeys(wanted) if _lookup(names, n, convention.aliases) is None]
    if names[0] != convention.root and convention.root not in missing:
        missing.insert(0, f"{convention.root} (as the root)")
    return missing


def detect_convention(
    skeleton: BvhSkeleton, conventions: Mapping[str, Convention], where: str
) -> Convention:
    """The one convention whose root, detect-rule joints and mapped joints the skeleton has.

    Several matches pick one from the first mapping file among them (a user's file is put
    before the built-ins), then the one mapping the most BVH joints. None raises a ValueError
    naming ``where``, every convention tried with the joints it missed, and the file's joints
    that no convention tried maps.
    """
    missing = {name: _missing(skeleton, conv) for name, conv in conventions.items()}
    matches = [name for name, miss in missing.items() if not miss]
    if matches:
        sources = list(dict.fromkeys(c.source for c in conventions.values()))

        def rank(n: str) -> tuple[int, int]:
            return sources.index(conventions[n].source), -sum(map(len, conventions[n].chains))

        best = min(matches, key=rank)
        return conventions[best]
    known = {a for conv in conventions.values() for a in _known_names(conv)}
    unmapped = [n for n in skeleton.names if n not in known]
    tried = "; ".join(
        f"{name} ({conventions[name].source}) lacks {_shorten(missing[name])}"
        for name in sorted(missing, key=lambda n: len(missing[n]))
    )
    raise ValueError(
        f"{where}: unknown skeleton (root {skeleton.names[0]!r}, {len(skeleton.joints)} joints): "
        f"no convention matches. Joints no convention maps: {_shorten(unmapped)}. Tried: "
        f"{tried}. {_mapping_hint()}"
    )


def _known_names(convention: Convention) -> set[str]:
    names = {convention.root, *convention.required, *(n for c in convention.chains for n in c)}
    return names | {a for n in list(names) for a in convention.aliases.get(n, ())}


def _shorten(names: Sequence[str], limit: int = 8) -> str:
    shown = ", ".join(repr(n) for n in names[:limit])
    return f"[{shown}{f', … ({len(names)} in all)' if len(names) > limit else ''}]"


def resolve_chains(
    skeleton: BvhSkeleton, convention: Convention, where: str
) -> list[tuple[int, ...]]:
    """BVH joint indices of each SMPL joint's chain; each must descend from the previous one."""
    names, parents = skeleton.names, skeleton.parents
    out = []
    for smpl_name, chain in zip(SMPL_MAP_NAMES, convention.chains, strict=True):
        idx = []
        for name in chain:
            i = _lookup(names, name, convention.aliases)
            if i is None:
                raise ValueError(
                    f"{where}: convention {convention.name!r} maps {smpl_name} to "
                    f"{name!r}, which the skeleton lacks. {_mapping_hint()}"
                )
            if idx and not _descends(parents, i, idx[-1]):
                raise ValueError(
                    f"{where}: {smpl_name}: chain {list(chain)} must go down the "
                    f"tree, but {name!r} does not descend from "
                    f"{names[idx[-1]]!r}"
                )
            idx.append(i)
        out.append(tuple(idx))
    unmapped = [SMPL_MAP_NAMES[j] for j in _REQUIRED if not out[j]]
    if unmapped:
        raise ValueError(
            f"{where}: convention {convention.name!r} leaves {unmapped} unmapped; "
            "the pelvis, hips, knees, ankles and head are needed for the scale "
            "and the root translation"
        )
    return out


def _descends(parents: np.ndarray, joint: int, ancestor: int) -> bool:
    while joint >= 0:
        joint = int(parents[joint])
        if joint == ancestor:
            return True
    return False


def _smpl_children(joint: int) -> list[int]:
    return [c for c, p in enumerate(SMPL_PARENTS) if p == joint]


def _unit(v: np.ndarray, what: str) -> np.ndarray:
    n = np.linalg.norm(v)
    if n < 1e-9:
        raise ValueError(f"rest alignment: {what} has zero length")
    return v / n


def _swing(u: np.ndarray, v: np.ndarray) -> np.ndarray:
    """The smallest rotation taking direction ``u`` onto direction ``v`` (3×3)."""
    u, v = _unit(u, "SMPL bone"), _unit(v, "BVH bone")
    axis, cos = np.cross(u, v), float(np.dot(u, v))
    sin = np.linalg.norm(axis)
    if sin < 1e-9:
        if cos > 0:
            return np.eye(3)
        perp = np.cross(u, [1.0, 0.0, 0.0] if abs(u[0]) < 0.9 else [0.0, 1.0, 0.0])
        return Rotation.from_rotvec(np.pi * _unit(perp, "axis")).as_matrix()
    return Rotation.from_rotvec(axis / sin * np.arctan2(sin, cos)).as_matrix()


def _frame(primary: np.ndarray, secondary: np.ndarray) -> np.ndarray:
    e1 = _unit(primary, "primary axis")
    e2 = _unit(secondary - np.dot(secondary, e1) * e1, "secondary axis")
    return np.stack([e1, e2, np.cross(e1, e2)], axis=1)


def _stand_in(
    skeleton: BvhSkeleton, rest: np.ndarray, frames: np.ndarray, joint: int
) -> np.ndarray | None:
    """Mean T-pose position of a BVH joint's children and End Site (None when it has neither)."""
    points = [rest[c] for c in skeleton.children(joint)]
    end = skeleton.joints[joint].end_site
    if end is not None:
        points.append(rest[joint] + frames[joint] @ end)
    return np.mean(points, axis=0) if points else None


def reference_positions(skeleton: BvhSkeleton, frames: np.ndarray | None = None) -> np.ndarray:
    """(J, 3) joint positions (file units) with every joint at its T-pose global rotation
    ``frames`` (J, 3, 3) (:meth:`Convention.reference_rotations`; None = the all-zero pose)."""
    if frames is None:
        return skeleton.rest_positions()
    pos = np.zeros((len(skeleton.joints), 3))
    for i, joint in enumerate(skeleton.joints):
        p = joint.parent
        pos[i] = joint.offset if p < 0 else pos[p] + frames[p] @ joint.offset
    return pos


def _mean_vector(points: Mapping[int, np.ndarray] | np.ndarray, ends: tuple) -> np.ndarray:
    """Mean of ``points[k] for k in ends[1]`` minus the mean over ``ends[0]``."""
    start, stop = ends
    return np.mean([points[k] for k in stop], axis=0) - np.mean([points[k] for k in start], axis=0)


def rest_alignment(
    skeleton: BvhSkeleton,
    chains: Sequence[tuple[int, ...]],
    rest_joints: np.ndarray,
    frames: np.ndarray | None = None,
) -> np.ndarray:
    """(24, 3, 3) alignments ``A_j`` with ``F_b @ A_j @ (SMPL rest bone) ∥ (BVH T-pose bone)``.

    ``rest_joints`` (24, 3) are the SMPL joints in the rest pose (see the module docstring);
    ``frames`` (J, 3, 3) the BVH joints' global rotations ``F`` in the T-pose (None: the
    identity, the all-zero pose is the T-pose). The world-frame correction ``W_j`` (swing or
    two-vector frame, computed between the two T-poses) gives ``A_j = F_b⁻¹ W_j``.
    """
    frames = np.broadcast_to(np.eye(3), (len(skeleton.joints), 3, 3)) if frames is None else frames
    rest = reference_positions(skeleton, frames)
    tol = 1e-6 * skeleton_extent(rest)
    drivers = [c[-1] if c else None for c in chains]
    bvh_at = {j: rest[b] for j, b in enumerate(drivers) if b is not None}
    align = np.empty((NUM_JOINTS, 3, 3))  # the world-frame corrections W_j, then A_j
    for j in range(NUM_JOINTS):
        parent_align = align[SMPL_PARENTS[j]] if j else np.eye(3)
        frame = _FRAME_ALIGNED.get(j)
        target = _descendant_target(j, bvh_at, tol)
        children = _smpl_children(j)
        stand_in = None if drivers[j] is None else _stand_in(skeleton, rest, frames, drivers[j])
        if drivers[j] is None:
            align[j] = parent_align  # unused (identity local rotation)
        elif frame is not None and all(k in bvh_at for ends in frame for e in ends for k in e):
            primary, secondary = frame
            smpl = _frame(_mean_vector(rest_joints, primary), _mean_vector(rest_joints, secondary))
            bvh = _frame(_mean_vector(bvh_at, primary), _mean_vector(bvh_at, secondary))
            align[j] = bvh @ smpl.T
        elif target is not None:
            align[j] = _swing(rest_joints[target] - rest_joints[j], bvh_at[target] - bvh_at[j])
        elif len(children) == 1 and stand_in is not None and _apart(stand_in, bvh_at[j], tol):
            align[j] = _swing(rest_joints[children[0]] - rest_joints[j], stand_in - bvh_at[j])
        else:
            align[j] = parent_align
    mapped = [j for j, b in enumerate(drivers) if b is not None]
    align[mapped] = np.einsum("jba,jbc->jac", frames[[drivers[j] for j in mapped]], align[mapped])
    return align


def _apart(a: np.ndarray, b: np.ndarray, tol: float) -> bool:
    return bool(np.linalg.norm(a - b) > tol)


def _descendant_target(joint: int, bvh_at: Mapping[int, np.ndarray], tol: float) -> int | None:
    """The nearest mapped SMPL descendant along a single-child path whose BVH joint is apart."""
    if joint not in bvh_at:
        return None
    children = _smpl_children(joint)
    while len(children) == 1:
        c = children[0]
        if c in bvh_at and _apart(bvh_at[c], bvh_at[joint], tol):
            return c
        children = _smpl_children(c)
    return None


def skeleton_extent(points: np.ndarray) -> float:
    """Largest side of the bounding box of ``points`` (N, 3) (a scale for tolerances)."""
    return float(np.ptp(points, axis=0).max())


def skeleton_height(points: Mapping[int, np.ndarray] | np.ndarray) -> float:
    """Height from the SMPL-indexed rest ``points``: legs (ankle → knee → hip, mean of both
    sides, along the bones, so abducted rest legs measure the same) plus hips → head in y."""
    legs = [
        np.linalg.norm(points[k] - points[a]) + np.linalg.norm(points[h] - points[k])
        for a, k, h in _LEGS
    ]
    hips_y = 0.5 * (points[1][1] + points[2][1])
    return float(np.mean(legs) + points[_HEAD][1] - hips_y)


@dataclass(frozen=True)
class RetargetTarget:
    """The body a BVH is retargeted onto: its rest ``joints`` (24, 3) (T-pose, +Y up, facing
    +Z, metres) and ``floor``, the y of its soles in that rest pose."""

    joints: np.ndarray
    floor: float

    def __post_init__(self) -> None:
        joints = np.asarray(self.joints, dtype=np.float64)
        if joints.shape != (NUM_JOINTS, 3) or not np.isfinite(joints).all():
            raise ValueError(f"RetargetTarget.joints: expected finite (24, 3), got {joints.shape}")
        if not self.floor < joints[list(_FEET), 1].min():
            raise ValueError(f"RetargetTarget.floor: {self.floor} must lie below the feet joints")
        object.__setattr__(self, "joints", joints)
        object.__setattr__(self, "floor", float(self.floor))

    def digest(self) -> str:
        """A content hash (part of the cache key)."""
        payload = np.round(np.append(self.joints.ravel(), self.floor), 6).tobytes()
        return hashlib.sha256(payload).hexdigest()[:16]


def target_from_body(body: BodyModel, betas: np.ndarray | None = None) -> RetargetTarget:
    """A body model (e.g. a user's SMPL file, :class:`meva.geometry.body.BodyModel`) as target."""
    import torch

    b = None if betas is None else torch.as_tensor(betas, dtype=body.J_template.dtype)
    with torch.no_grad():
        joints = body.rest_joints(b).double().numpy()
        floor = float(body.rest_vertices(b)[..., 1].min())
    return RetargetTarget(joints, floor)


def builtin_target(betas: np.ndarray | None = None) -> RetargetTarget:
    """The built-in body (shape ``betas``, default the mean shape) as a retargeting target."""
    from meva.geometry.builtin_body import builtin_joints, builtin_vertices

    return RetargetTarget(builtin_joints(betas), float(builtin_vertices(betas)[:, 1].min()))


def calibration_frames(global_rot: np.ndarray, drivers: Sequence[int], fps: float) -> int:
    """Number of leading calibration frames (T-pose and blend-out) to drop; see the module doc."""
    rel = global_rot[:, drivers]  # (T, K, 3, 3), mapped joints only
    if rel.shape[0] < 3:
        return 0
    # Each mapped joint's global rotation from frame t to t+1 (catches the root's turns too).
    step = np.einsum("tkba,tkbc->tkac", rel[:-1], rel[1:])
    cos = np.clip((np.trace(step, axis1=2, axis2=3) - 1.0) / 2.0, -1.0, 1.0)
    speed = np.degrees(np.arccos(cos)).max(axis=1) * fps  # (T-1,) degrees per second
    limit = max(1.5 * float(np.median(speed)), CALIBRATION_MIN_SPEED)
    max_frames = min(int(CALIBRATION_MAX_SECONDS * fps), len(speed) - 1)
    count = 0
    while count < max_frames and speed[count] > limit:
        count += 1
    return count


def retarget(
    motion: BvhMotion,
    convention: Convention,
    target: RetargetTarget,
    skip_frames: int | None = None,
) -> tuple[np.ndarray, np.ndarray, int]:
    """Retarget ``motion`` onto ``target`` as SMPL-24, at the file's own frame rate.

    Returns (poses (T', 24, 3) axis-angle, trans (T', 3) metres, dropped calibration frames).
    ``skip_frames`` overrides the calibration detection.
    """
    where = motion.path
    chains = resolve_chains(motion.skeleton, convention, where)
    drivers = [c[-1] if c else None for c in chains]
    rest_joints = target.joints
    frames = convention.reference_rotations(motion.skeleton)
    align = rest_alignment(motion.skeleton, chains, rest_joints, frames)
    glob_r, glob_p = forward_kinematics(motion)
    mapped = sorted({b for b in drivers if b is not None})
    if skip_frames is not None:
        drop = skip_frames
    elif convention.calibration_frames:
        drop = calibration_frames(glob_r, mapped, motion.fps)
    else:
        drop = 0  # a convention whose files have none (Bandai: the detector misfires on some)
    if not 0 <= drop < motion.num_frames:
        raise ValueError(f"{where}: cannot drop {drop} calibration frames of {motion.num_frames}")
    glob_r, glob_p = glob_r[drop:], glob_p[drop:]
    smpl_glob = np.empty((glob_r.shape[0], NUM_JOINTS, 3, 3))
    for j in range(NUM_JOINTS):
        parent_glob = smpl_glob[:, SMPL_PARENTS[j]] if j else None
        smpl_glob[:, j] = parent_glob if drivers[j] is None else glob_r[:, drivers[j]] @ align[j]
    local = smpl_glob.copy()
    parents = list(SMPL_PARENTS[1:])
    local[:, 1:] = np.einsum("tjba,tjbc->tjac", smpl_glob[:, parents], smpl_glob[:, 1:])
    poses = Rotation.from_matrix(local.reshape(-1, 3, 3)).as_rotvec().reshape(-1, NUM_JOINTS, 3)
    bvh_rest = reference_positions(motion.skeleton, frames)
    scale = skeleton_height(rest_joints) / skeleton_height(
        {j: bvh_rest[b] for j, b in enumerate(drivers) if b is not None}
    )
    hips_bvh = 0.5 * (glob_p[:, drivers[1]] + glob_p[:, drivers[2]]) * scale
    hips_rest = 0.5 * (rest_joints[1] + rest_joints[2]) - rest_joints[0]
    pelvis = hips_bvh - np.einsum("tab,b->ta", smpl_glob[:, 0], hips_rest)
    feet_y = _joint_positions(smpl_glob, pelvis, rest_joints)[:, list(_FEET), 1].min(axis=1)
    clearance = rest_joints[list(_FEET), 1].min() - target.floor
    pelvis[:, 1] += clearance - np.percentile(feet_y, FLOOR_PERCENTILE)
    return poses, pelvis - rest_joints[0], drop


def _joint_positions(glob: np.ndarray, pelvis: np.ndarray, rest: np.ndarray) -> np.ndarray:
    """(T, 24, 3) SMPL joint positions from global rotations (T, 24, 3, 3) and the pelvis."""
    pos = np.empty((*glob.shape[:2], 3))
    pos[:, 0] = pelvis
    for j in range(1, NUM_JOINTS):
        p = SMPL_PARENTS[j]
        pos[:, j] = pos[:, p] + glob[:, p] @ (rest[j] - rest[p])
    return pos


def cmu_subject(stem: str) -> str:
    """CMU naming: the subject is the number before the first underscore (``02_01`` → ``2``)."""
    head = stem.split("_", 1)[0]
    return str(int(head)) if head.isdigit() else head


def load_bvh(
    path: str | os.PathLike,
    mapping_file: str | os.PathLike | None = None,
    convention: str | None = None,
    cache_dir: str | os.PathLike | None = None,
    target: RetargetTarget | None = None,
    target_fps: float | None = CANONICAL_FPS,
    subject: str | None = None,
    skip_frames: int | None = None,
) -> MotionClip:
    """Read the BVH file at ``path`` (plain or ``.bvh.xz`` / ``.gz`` / ``.bz2``) and retarget it
    to a SMPL-24 clip.

    Args:
        mapping_file: a conventions JSON (the layout of ``skeleton_conventions.json``) whose
            conventions are tried before the built-in ones (:func:`builtin_conventions`);
            None = the built-ins only.
        convention: force a convention by name (default: detected).
        cache_dir: where converted clips are cached (keyed by the file's bytes as stored,
            this converter's version, the conventions, the target and the options); None = off.
        target: the body retargeted onto (default: the built-in body, mean shape).
        target_fps: output frame rate (None keeps the file's own).
        subject: performer id (default: the CMU subject, the number before the underscore).
        skip_frames: leading frames to drop (default: detect calibration frames).
    """
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"BVH file not found: {path}")
    conventions = conventions_for(mapping_file)
    if convention is not None and convention not in conventions:
        raise ValueError(
            f"convention: {convention!r} is not a known convention (the built-ins"
            f"{'' if mapping_file is None else f' and {mapping_file}'} have {sorted(conventions)})"
        )
    content = path.read_bytes()
    target = builtin_target() if target is None else target
    name = bvh_stem(path)
    subject = cmu_subject(name) if subject is None else str(subject)
    cache = None if cache_dir is None else ClipCache(cache_dir)
    settings = {
        "conventions": sorted(c.digest() for c in conventions.values()),
        "convention": convention,
        "target": target.digest(),
        "fps": None if target_fps is None else float(target_fps),
        "skip": skip_frames,
        "subject": subject,
        "name": name,
    }
    key = ClipCache.key(content, CONVERTER_VERSION, settings)
    if cache is not None and (cached := cache.load(key)) is not None:
        return cached
    chosen = conventions.get(convention) if convention is not None else None
    clip = _convert(path, content, conventions, chosen, target, subject, skip_frames)
    if target_fps is not None:
        clip = resample_clip(clip, target_fps)
    if cache is not None:
        cache.store(key, clip)
    return clip


def conventions_for(mapping_file: str | os.PathLike | None) -> dict[str, Convention]:
    """The conventions a file is matched against: those of ``mapping_file`` first (they win
    over a built-in of the same name and over any built-in that also matches), then the
    built-in ones."""
    builtin = builtin_conventions()
    if mapping_file is None:
        return dict(builtin)
    user = load_conventions(mapping_file)
    return {**user, **{k: v for k, v in builtin.items() if k not in user}}


def _convert(
    path: Path,
    content: bytes,
    conventions: Mapping[str, Convention],
    chosen: Convention | None,
    target: RetargetTarget,
    subject: str,
    skip_frames: int | None,
) -> MotionClip:
    """Parse ``content`` (the bytes of ``path``) and retarget it with ``chosen`` (None: detect
    the convention among ``conventions``), at the file's own frame rate."""
    motion = parse_bvh(decompress_bvh(content, path), where=str(path))
    if chosen is None:
        chosen = detect_convention(motion.skeleton, conventions, str(path))
    poses, trans, dropped = retarget(motion, chosen, target, skip_frames)
    log.debug("%s: convention %s, dropped %d calibration frames", path, chosen.name, dropped)
    return MotionClip(
        poses=poses, trans=trans, fps=motion.fps, source="bvh", subject=subject, name=bvh_stem(path)
    )
