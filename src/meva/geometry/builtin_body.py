"""The built-in body: an SMPL-format body model generated procedurally (no data file).

What it is:

- SMPL's 24-joint tree and joint order (:mod:`meva.geometry.joints`), human proportions, about
  1.70 m from head top to sole at β = 0, left/right symmetric (x → −x with
  :data:`~meva.geometry.joints.SMPL24_MIRROR` maps it onto itself);
- rest pose as SMPL's: T-pose facing +Z, +Y up, +X towards the body's left, metres, with the
  **pelvis joint at the origin for every β** (the soles are about 0.93 m below it at β = 0);
- a coarse closed mesh: one closed capsule per body part (24 parts, one per joint, each an
  elliptic cylinder with half-ellipsoid caps, 9 rings of 16 vertices plus 2 poles: 3504
  vertices, 6912 outward-facing triangles). A part hangs from its joint towards its child
  (the pelvis part spans the hips, the head, toes and fingers end at an end site);
- 10 shape coefficients, each a symmetric change of the design (per unit): β0 overall size
  (+6 %, so height grows monotonically), β1 girth, β2 leg length, β3 shoulder width, β4 hip
  width, β5 arm length, β6 torso length, β7 torso depth, β8 limb girth, β9 head size;
- skinning weights that blend across joints: 1/2 at each joint, fading with a smoothstep over
  5 cm (at most 45 % of the part's length) into the parent part and the child part;
- a joint regressor that is exact by construction: every vertex is linear in β (the part
  frames are fixed at β = 0), and joint j is the mean of one ring of 16 vertices centred on it,
  so ``J_regressor @ v_shaped(β)`` equals the designed joints for every β;
- ``posedirs`` is ``None`` (all zero): the built-in body has no pose-corrective shapes.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

from meva.geometry.body_arrays import NUM_BETAS, NUM_JOINTS, BodyArrays
from meva.geometry.easing import smoothstep
from meva.geometry.joints import SMPL24_NAMES, SMPL_PARENTS

__all__ = ["builtin_arrays", "builtin_joints", "builtin_vertex_mirror", "builtin_vertices"]

RING_VERTICES = 16
CYLINDER_RINGS = (0.0, 0.25, 0.5, 0.75, 1.0)
CAP_LATITUDES_DEG = (60.0, 30.0)  # start cap, from the pole towards the cylinder
BLEND_LENGTH = 0.05  # metres of skinning blend on each side of a joint
BLEND_MAX_FRACTION = 0.45  # of the part's length, so the two blends of a part never overlap

# Rest positions at β = 0 of the joints (centre and left side) and of the end sites, metres,
# pelvis at the origin. The right side is the mirror image (x → −x).
_REST_POSITIONS: dict[str, tuple[float, float, float]] = {
    "pelvis": (0.0, 0.0, 0.0),
    "l_hip": (0.07, -0.085, 0.0),
    "spine1": (0.0, 0.10, -0.02),
    "l_knee": (0.085, -0.47, 0.005),
    "spine2": (0.0, 0.23, -0.005),
    "l_ankle": (0.09, -0.865, -0.035),
    "spine3": (0.0, 0.285, 0.01),
    "l_foot": (0.10, -0.905, 0.09),
    "neck": (0.0, 0.50, -0.025),
    "l_collar": (0.075, 0.41, -0.01),
    "head": (0.0, 0.585, 0.02),
    "l_shoulder": (0.175, 0.445, -0.02),
    "l_elbow": (0.435, 0.44, -0.035),
    "l_wrist": (0.685, 0.44, -0.03),
    "l_hand": (0.77, 0.435, -0.035),
    # end sites: where the parts without a child joint end
    "l_pelvis_end": (0.075, 0.0, 0.0),
    "head_end": (0.0, 0.69, 0.03),
    "l_toe_end": (0.10, -0.91, 0.15),
    "l_finger_end": (0.86, 0.43, -0.035),
}
_SITE_PARENTS = {"l_pelvis_end": "pelvis", "head_end": "head", "l_toe_end": "l_foot",
                 "l_finger_end": "l_hand"}  # fmt: skip

# Which shape group scales each point's offset from its parent.
_POINT_GROUP = {
    "l_hip": "hip", "l_pelvis_end": "hip", "spine1": "torso", "spine2": "torso",
    "spine3": "torso", "neck": "torso", "l_collar": "shoulder", "l_shoulder": "shoulder",
    "l_knee": "leg", "l_ankle": "leg", "l_foot": "foot", "l_toe_end": "foot",
    "l_elbow": "arm", "l_wrist": "arm", "l_hand": "hand", "l_finger_end": "hand",
    "head": "head", "head_end": "head",
}  # fmt: skip

_ALL = ("hip", "torso", "shoulder", "leg", "foot", "arm", "hand", "head")
# Per β_k: relative change per unit of each group's offsets, per axis (x, y, z).
_OFFSET_SCALE: tuple[dict[str, tuple[float, float, float]], ...] = (
    {g: (0.06, 0.06, 0.06) for g in _ALL},  # β0 overall size
    {"hip": (0.03, 0.0, 0.0)},  # β1 girth
    {"leg": (0.07, 0.07, 0.07), "foot": (0.03, 0.03, 0.03)},  # β2 leg length
    {"shoulder": (0.12, 0.0, 0.0)},  # β3 shoulder width
    {"hip": (0.12, 0.0, 0.0)},  # β4 hip width
    {"arm": (0.07, 0.07, 0.07), "hand": (0.04, 0.04, 0.04)},  # β5 arm length
    {"torso": (0.0, 0.07, 0.0), "shoulder": (0.0, 0.07, 0.0)},  # β6 torso length
    {},  # β7 torso depth (radii only)
    {},  # β8 limb girth (radii only)
    {"head": (0.08, 0.08, 0.08)},  # β9 head size
)

_RADIUS_GROUPS = ("torso", "chest", "neck", "leg", "foot", "shoulder", "arm", "hand", "head")
# Per β_k: relative change per unit of each radius group's (u, w) cross-section radii; the caps
# scale with the mean of the two.
_RADIUS_SCALE: tuple[dict[str, tuple[float, float]], ...] = (
    {g: (0.06, 0.06) for g in _RADIUS_GROUPS},  # β0 overall size
    {"torso": (0.10, 0.10), "chest": (0.10, 0.10), "neck": (0.06, 0.06), "leg": (0.08, 0.08),
     "arm": (0.08, 0.08), "shoulder": (0.06, 0.06)},  # β1 girth
    {},  # β2 leg length
    {"chest": (0.06, 0.0), "shoulder": (0.04, 0.04)},  # β3 shoulder width
    {},  # β4 hip width
    {},  # β5 arm length
    {},  # β6 torso length
    {"torso": (0.0, 0.12), "chest": (0.0, 0.10)},  # β7 torso depth
    {"leg": (0.10, 0.10), "arm": (0.10, 0.10), "shoulder": (0.05, 0.05)},  # β8 limb girth
    {"head": (0.08, 0.08), "neck": (0.03, 0.03)},  # β9 head size
)  # fmt: skip


@dataclass(frozen=True)
class _PartSpec:
    """One capsule: driven by ``joint``, axis from point ``start`` to point ``end``."""

    joint: str
    start: str
    end: str
    joint_ring: float  # cylinder parameter t of the ring whose mean is the joint
    radii_start: tuple[float, float]  # (u, w) semi-axes at the start, metres
    radii_end: tuple[float, float]
    caps: tuple[float, float]  # half-ellipsoid cap lengths at (start, end), metres
    radius_group: str
    blend_parent: bool  # blend into the parent joint near the start
    blend_child: str | None  # the child joint the end blends into, if the end is a joint


_LEFT_AND_CENTRE_PARTS: tuple[_PartSpec, ...] = (
    _PartSpec("pelvis", "r_pelvis_end", "l_pelvis_end", 0.5, (0.10, 0.115), (0.10, 0.115),
              (0.07, 0.07), "torso", False, None),
    _PartSpec("l_hip", "l_hip", "l_knee", 0.0, (0.085, 0.085), (0.055, 0.06), (0.06, 0.05),
              "leg", True, "l_knee"),
    _PartSpec("spine1", "spine1", "spine2", 0.0, (0.14, 0.10), (0.14, 0.10), (0.05, 0.04),
              "torso", True, "spine2"),
    _PartSpec("l_knee", "l_knee", "l_ankle", 0.0, (0.055, 0.06), (0.04, 0.045), (0.05, 0.04),
              "leg", True, "l_ankle"),
    _PartSpec("spine2", "spine2", "spine3", 0.0, (0.145, 0.10), (0.15, 0.105), (0.04, 0.04),
              "torso", True, "spine3"),
    _PartSpec("l_ankle", "l_ankle", "l_foot", 0.0, (0.04, 0.055), (0.045, 0.025), (0.05, 0.02),
              "foot", True, "l_foot"),
    _PartSpec("spine3", "spine3", "neck", 0.0, (0.155, 0.11), (0.13, 0.085), (0.04, 0.04),
              "chest", True, "neck"),
    _PartSpec("l_foot", "l_foot", "l_toe_end", 0.0, (0.045, 0.025), (0.035, 0.02), (0.02, 0.02),
              "foot", True, None),
    _PartSpec("neck", "neck", "head", 0.0, (0.055, 0.055), (0.05, 0.05), (0.03, 0.02),
              "neck", True, "head"),
    _PartSpec("l_collar", "l_collar", "l_shoulder", 0.0, (0.06, 0.06), (0.055, 0.055),
              (0.04, 0.04), "shoulder", True, "l_shoulder"),
    _PartSpec("head", "head", "head_end", 0.0, (0.06, 0.075), (0.075, 0.095), (0.04, 0.08),
              "head", True, None),
    _PartSpec("l_shoulder", "l_shoulder", "l_elbow", 0.0, (0.05, 0.05), (0.04, 0.04),
              (0.05, 0.04), "arm", True, "l_elbow"),
    _PartSpec("l_elbow", "l_elbow", "l_wrist", 0.0, (0.04, 0.04), (0.03, 0.025), (0.035, 0.025),
              "arm", True, "l_wrist"),
    _PartSpec("l_wrist", "l_wrist", "l_hand", 0.0, (0.02, 0.04), (0.015, 0.045), (0.02, 0.02),
              "hand", True, "l_hand"),
    _PartSpec("l_hand", "l_hand", "l_finger_end", 0.0, (0.012, 0.04), (0.01, 0.035),
              (0.015, 0.015), "hand", True, None),
)  # fmt: skip


def _mirror_name(name: str) -> str:
    """Left ↔ right point name (centre names are their own mirror)."""
    if name.startswith("l_"):
        return "r_" + name[2:]
    if name.startswith("r_"):
        return "l_" + name[2:]
    return name


def _all_parts() -> list[_PartSpec]:
    """The 24 parts in joint order: the listed ones plus the mirror images of the left ones."""
    parts = {p.joint: p for p in _LEFT_AND_CENTRE_PARTS}
    for p in _LEFT_AND_CENTRE_PARTS:
        if p.joint.startswith("l_"):
            child = _mirror_name(p.blend_child) if p.blend_child else None
            parts[_mirror_name(p.joint)] = _PartSpec(
                _mirror_name(p.joint), _mirror_name(p.start), _mirror_name(p.end), p.joint_ring,
                p.radii_start, p.radii_end, p.caps, p.radius_group, p.blend_parent, child,
            )  # fmt: skip
    return [parts[name] for name in SMPL24_NAMES]


def _point_table() -> tuple[list[str], list[int], np.ndarray, np.ndarray]:
    """All points (24 joints, then end sites): names, parent index, rest offset, β offset scale.

    Returns ``names``, ``parents`` (-1 for the pelvis), ``offsets`` (P, 3) at β = 0 and
    ``scale`` (P, 10, 3): d offset / d β_k = offset · scale[:, k] (per axis).
    """
    mirror = np.array([-1.0, 1.0, 1.0])
    rest = {}
    for name, pos in _REST_POSITIONS.items():
        rest[name] = np.array(pos)
        rest[_mirror_name(name)] = np.array(pos) * (mirror if name.startswith("l_") else 1.0)
    sites = sorted({_mirror_name(s) for s in _SITE_PARENTS} | set(_SITE_PARENTS))
    names = list(SMPL24_NAMES) + sites
    parent_names = [None if p < 0 else SMPL24_NAMES[p] for p in SMPL_PARENTS]
    for s in sites:
        parent_names.append(_mirror_name(_SITE_PARENTS[_mirror_name(s)]) if s.startswith("r_")
                            else _SITE_PARENTS[s])  # fmt: skip
    parents = [-1 if p is None else names.index(p) for p in parent_names]
    offsets = np.stack(
        [rest[n] - (rest[names[p]] if p >= 0 else 0.0) for n, p in zip(names, parents, strict=True)]
    )
    scale = np.zeros((len(names), NUM_BETAS, 3))
    for i, name in enumerate(names):
        group = _POINT_GROUP.get(_mirror_name(name) if name.startswith("r_") else name)
        for k, table in enumerate(_OFFSET_SCALE):
            if group in table:
                scale[i, k] = table[group]
    return names, parents, offsets, scale


def _point_positions(betas: np.ndarray) -> dict[str, np.ndarray]:
    """Positions of all points for ``betas`` (10,): offsets scaled linearly, summed down a tree."""
    names, parents, offsets, scale = _point_table()
    scaled = offsets * (1.0 + np.einsum("k,pka->pa", betas, scale))
    pos = np.zeros_like(scaled)
    for i, p in enumerate(parents):  # parents precede children in the table
        pos[i] = scaled[i] + (pos[p] if p >= 0 else 0.0)
    return dict(zip(names, pos, strict=True))


def builtin_joints(betas: np.ndarray | None = None) -> np.ndarray:
    """The designed rest joints (24, 3) for ``betas`` (10,), computed from the design directly.

    Independent of the mesh and the regressor: ``J_regressor @ v_shaped`` must equal it.
    """
    b = _betas(betas)
    pos = _point_positions(b)
    return np.stack([pos[name] for name in SMPL24_NAMES])


def _betas(betas: np.ndarray | None) -> np.ndarray:
    b = np.zeros(NUM_BETAS) if betas is None else np.asarray(betas, dtype=np.float64)
    if b.shape != (NUM_BETAS,):
        raise ValueError(f"betas: expected shape ({NUM_BETAS},), got {b.shape}")
    return b


def _frame(direction: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Cross-section axes (u, w) for an axis ``direction``, so that (u, w, d) is right-handed.

    u is the lateral +X direction made orthogonal to d, or +Y for parts running along X (arms,
    collars, pelvis), so elliptic radii mean width and depth.
    """
    ref = np.array([1.0, 0.0, 0.0]) if abs(direction[0]) < 0.7 else np.array([0.0, 1.0, 0.0])
    u = ref - ref.dot(direction) * direction
    u /= np.linalg.norm(u)
    return u, np.cross(direction, u)


def _radius_factor(group: str, betas: np.ndarray) -> np.ndarray:
    """(u, w) radius factors 1 + Σ β_k s_k for ``group``."""
    factor = np.ones(2)
    for k, table in enumerate(_RADIUS_SCALE):
        if group in table:
            factor += betas[k] * np.array(table[group])
    return factor


def _part_rings(spec: _PartSpec, pos: dict[str, np.ndarray], pos0: dict[str, np.ndarray],
                betas: np.ndarray) -> tuple[np.ndarray, np.ndarray]:  # fmt: skip
    """Vertices (2 + 9·16, 3) of one part for ``betas``, and their axial coordinate at β = 0.

    Order: start pole, start-cap rings, cylinder rings, end-cap rings, end pole. The axis
    direction and the cross-section axes come from the β = 0 design (``pos0``), which keeps
    every vertex linear in β.
    """
    axis0 = pos0[spec.end] - pos0[spec.start]
    length0 = float(np.linalg.norm(axis0))
    d = axis0 / length0
    u, w = _frame(d)
    start, end = pos[spec.start], pos[spec.end]
    fu, fw = _radius_factor(spec.radius_group, betas)
    fcap = 0.5 * (fu + fw)
    ra = np.array(spec.radii_start) * (fu, fw)
    rb = np.array(spec.radii_end) * (fu, fw)
    ca, cb = spec.caps[0] * fcap, spec.caps[1] * fcap
    theta = 2.0 * np.pi * np.arange(RING_VERTICES) / RING_VERTICES
    circle = np.stack([np.cos(theta), np.sin(theta)], axis=1)  # (M, 2)

    def ring(centre: np.ndarray, radii: np.ndarray) -> np.ndarray:
        return centre + (circle[:, :1] * radii[0]) * u + (circle[:, 1:] * radii[1]) * w

    rings, axial = [start - ca * d], [-spec.caps[0]]
    for lat in np.radians(CAP_LATITUDES_DEG):
        rings.append(ring(start - ca * np.sin(lat) * d, ra * np.cos(lat)))
        axial.append(-spec.caps[0] * np.sin(lat))
    for t in CYLINDER_RINGS:
        rings.append(ring((1.0 - t) * start + t * end, (1.0 - t) * ra + t * rb))
        axial.append(t * length0)
    for lat in np.radians(CAP_LATITUDES_DEG[::-1]):
        rings.append(ring(end + cb * np.sin(lat) * d, rb * np.cos(lat)))
        axial.append(length0 + spec.caps[1] * np.sin(lat))
    rings.append(end + cb * d)
    axial.append(length0 + spec.caps[1])
    rings = [np.atleast_2d(r) for r in rings]
    verts = np.concatenate(rings)
    s = np.concatenate([np.full(len(r), a) for r, a in zip(rings, axial, strict=True)])
    return verts, s


def _part_faces(offset: int) -> np.ndarray:
    """Outward triangles of one part whose vertices start at ``offset`` (layout of _part_rings)."""
    M, R = RING_VERTICES, len(CAP_LATITUDES_DEG) * 2 + len(CYLINDER_RINGS)
    k = np.arange(M)
    k1 = (k + 1) % M
    first = 1 + np.arange(R)[:, None] * M  # first vertex of each ring
    faces = [np.stack([np.zeros(M, int), first[0] + k1, first[0] + k], axis=1)]
    for i in range(R - 1):
        a, b = first[i] + k, first[i] + k1
        c, e = first[i + 1] + k1, first[i + 1] + k
        faces += [np.stack([a, b, c], axis=1), np.stack([a, c, e], axis=1)]
    pole = 1 + R * M
    last = first[R - 1]
    faces.append(np.stack([last + k, last + k1, np.full(M, pole)], axis=1))
    return np.concatenate(faces) + offset


def _part_weights(spec: _PartSpec, s: np.ndarray, length: float) -> np.ndarray:
    """Skinning weights (n, 24) of one part's vertices from their axial coordinate ``s``."""
    index = {name: j for j, name in enumerate(SMPL24_NAMES)}
    j = index[spec.joint]
    blend = min(BLEND_LENGTH, BLEND_MAX_FRACTION * length)
    weights = np.zeros((len(s), NUM_JOINTS))
    to_parent = smoothstep(0.5 - s / (2 * blend)) if spec.blend_parent else np.zeros_like(s)
    to_child = (smoothstep(0.5 - (length - s) / (2 * blend)) if spec.blend_child
                else np.zeros_like(s))  # fmt: skip
    if spec.blend_parent:
        weights[:, SMPL_PARENTS[j]] += to_parent
    if spec.blend_child:
        weights[:, index[spec.blend_child]] += to_child
    weights[:, j] += 1.0 - to_parent - to_child
    return weights


def builtin_vertices(betas: np.ndarray | None = None) -> np.ndarray:
    """Rest-pose vertices (V, 3) of the built-in body for ``betas`` (10,), from the design."""
    b = _betas(betas)
    pos, pos0 = _point_positions(b), _point_positions(np.zeros(NUM_BETAS))
    return np.concatenate([_part_rings(p, pos, pos0, b)[0] for p in _all_parts()])


def builtin_arrays() -> BodyArrays:
    """Generate the built-in body's SMPL-format arrays (deterministic, float64)."""
    pos0 = _point_positions(np.zeros(NUM_BETAS))
    zeros = np.zeros(NUM_BETAS)
    template = builtin_vertices(zeros)
    shapedirs = np.stack([builtin_vertices(e) - template for e in np.eye(NUM_BETAS)], axis=-1)
    V = template.shape[0]
    regressor = np.zeros((NUM_JOINTS, V))
    weights, faces = [], []
    offset = 0
    ring_index = {t: len(CAP_LATITUDES_DEG) + i for i, t in enumerate(CYLINDER_RINGS)}
    for j, spec in enumerate(_all_parts()):
        verts, s = _part_rings(spec, pos0, pos0, zeros)
        length = float(np.linalg.norm(pos0[spec.end] - pos0[spec.start]))
        weights.append(_part_weights(spec, s, length))
        faces.append(_part_faces(offset))
        ring_start = offset + 1 + ring_index[spec.joint_ring] * RING_VERTICES
        regressor[j, ring_start : ring_start + RING_VERTICES] = 1.0 / RING_VERTICES
        offset += len(verts)
    return BodyArrays(
        v_template=template,
        shapedirs=shapedirs,
        posedirs=None,
        J_regressor=regressor,
        weights=np.concatenate(weights),
        parents=SMPL_PARENTS,
        faces=np.concatenate(faces),
        source="builtin",
    )


def builtin_vertex_mirror() -> np.ndarray:
    """Vertex permutation (V,) with ``mirror(v)[i] = v[perm[i]]`` under x → −x (rest pose)."""
    template = builtin_vertices()
    mirrored = template * np.array([-1.0, 1.0, 1.0])
    dist, perm = cKDTree(template).query(mirrored)
    if dist.max() > 1e-9:
        raise RuntimeError(f"built-in body is not left/right symmetric (max gap {dist.max():.3g})")
    return perm
