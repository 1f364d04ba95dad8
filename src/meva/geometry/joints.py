"""Joint sets and their orders: SMPL-24, common-14 (LSP order), H36M-17, and the L/R mirror.

Index conventions follow the SMPL kinematic tree (``SMPL_PARENTS``) and the community's common-14
order used by every MEVA/VIBE metric: rankle, rknee, rhip, lhip, lknee, lankle, rwrist, relbow,
rshoulder, lshoulder, lelbow, lwrist, neck, headtop. The common-14 pelvis is the midpoint of
joints 2 and 3 (the hips).
"""

from __future__ import annotations

SMPL24_NAMES: tuple[str, ...] = (
    "pelvis", "l_hip", "r_hip", "spine1", "l_knee", "r_knee", "spine2", "l_ankle", "r_ankle",
    "spine3", "l_foot", "r_foot", "neck", "l_collar", "r_collar", "head", "l_shoulder",
    "r_shoulder", "l_elbow", "r_elbow", "l_wrist", "r_wrist", "l_hand", "r_hand",
)  # fmt: skip

SMPL_PARENTS: tuple[int, ...] = (
    -1, 0, 0, 0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 9, 9, 12, 13, 14, 16, 17, 18, 19, 20, 21,
)  # fmt: skip

# SMPL-24 left/right mirror: swaps (1,2) (4,5) (7,8) (10,11) (13,14) (16,17) (18,19) (20,21)
# (22,23); its own inverse. Combine with (x, y, z) → (x, −y, −z) on axis-angle for a mirror
# through the x = 0 plane.
SMPL24_MIRROR: tuple[int, ...] = (
    0, 2, 1, 3, 5, 4, 6, 8, 7, 9, 11, 10, 12, 14, 13, 15, 17, 16, 19, 18, 21, 20, 23, 22,
)  # fmt: skip

COMMON14_NAMES: tuple[str, ...] = (
    "rankle", "rknee", "rhip", "lhip", "lknee", "lankle", "rwrist", "relbow", "rshoulder",
    "lshoulder", "lelbow", "lwrist", "neck", "headtop",
)  # fmt: skip

# Common-14 joints that are SMPL kinematic joints (the hips, neck and head top are not: SMPL's
# hip joints sit inside the pelvis, so the body model supplies its own surface-based definitions).
COMMON14_FROM_SMPL24: dict[int, int] = {0: 8, 1: 5, 4: 4, 5: 7, 6: 21, 7: 19, 8: 17, 9: 16,
                                        10: 18, 11: 20}  # fmt: skip

COMMON14_MIRROR: tuple[int, ...] = (5, 4, 3, 2, 1, 0, 11, 10, 9, 8, 7, 6, 12, 13)

COMMON14_PELVIS: tuple[int, int] = (2, 3)

H36M17_NAMES: tuple[str, ...] = (
    "hip", "lhip", "lknee", "lankle", "rhip", "rknee", "rankle", "spine", "neck", "head",
    "headtop", "lshoulder", "lelbow", "lwrist", "rshoulder", "relbow", "rwrist",
)  # fmt: skip

# Rows of J_regressor_h36m that give common-14 (the community's H36M_TO_J14).
H36M17_TO_COMMON14: tuple[int, ...] = (6, 5, 4, 1, 2, 3, 16, 15, 14, 11, 12, 13, 8, 10)


def smpl24_children(joint: int) -> list[int]:
    """All descendants of ``joint`` in the SMPL tree (not including itself), in index order."""
    if not 0 <= joint < len(SMPL_PARENTS):
        raise ValueError(f"joint: expected an SMPL-24 index in [0, 23], got {joint}")
    out: list[int] = []
    for j in range(joint + 1, len(SMPL_PARENTS)):
        p = SMPL_PARENTS[j]
        while p > joint:
            p = SMPL_PARENTS[p]
        if p == joint:
            out.append(j)
    return out
