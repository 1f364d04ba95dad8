"""A subject's skeleton for the motion generator: rest joints, foot soles, forward and inverse
kinematics, all in numpy and vectorised over frames.

The rig is read off a body model (:class:`~meva.geometry.body.BodyModel`) for one shape ``betas``:
the rest joints
(SMPL's tree, :data:`meva.geometry.joints.SMPL_PARENTS`) and, per foot, three sole points taken
from the mesh — the heel and the ball (rigid with the ankle joint) and the toe tip (rigid with
the toe joint). Forward kinematics here is SMPL's joint chain (no skinning), so the joints it gives
are exactly the body model's. Units are metres; world frame +Y up, facing +Z, +X to the left.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch

from meva.geometry.body import BodyModel
from meva.geometry.joints import SMPL_PARENTS
from meva.motion.synthetic.anatomy import ANKLE, HIP, KNEE, TOE, rot_x, rot_y

MIN_KNEE_FLEX = np.radians(2.0)  # the IK never locks the knee straight
MAX_KNEE_FLEX = np.radians(150.0)
MAX_HIP_TWIST = np.radians(40.0)
SOLE_BAND = 0.012  # vertices this close to the lowest one count as sole, metres
HEEL_BAND = 0.03  # the heel point is the rearmost foot vertex this close to the sole


@dataclass(frozen=True)
class BodyRig:
    """Rest skeleton of one subject.

    ``joints`` (24, 3) rest joints; ``offsets`` (24, 3) joint minus parent joint (the root's row
    is its rest position); ``heel``, ``ball``, ``toe`` (2, 3) rest sole points per side
    (left, right); ``sole_y`` the height of the soles in the rest pose.
    """

    joints: np.ndarray
    offsets: np.ndarray
    heel: np.ndarray
    ball: np.ndarray
    toe: np.ndarray
    sole_y: float

    @classmethod
    def from_body(cls, body: BodyModel, betas: np.ndarray | None = None) -> BodyRig:
        """Rig of ``body`` (any SMPL-format :class:`~meva.geometry.body.BodyModel`) for
        ``betas`` (10,)."""
        b = np.zeros(body.num_betas) if betas is None else np.asarray(betas, dtype=np.float64)
        if b.shape != (body.num_betas,):
            raise ValueError(f"betas: expected shape ({body.num_betas},), got {b.shape}")
        with torch.no_grad():
            tb = torch.as_tensor(b, dtype=body.v_template.dtype)
            joints = body.rest_joints(tb).double().numpy()
            verts = body.rest_vertices(tb).double().numpy()
            weights = body.weights.double().numpy()
        heel, ball, toe = np.zeros((2, 3)), np.zeros((2, 3)), np.zeros((2, 3))
        sole_y = []
        for side in (0, 1):
            a, t = ANKLE[side], TOE[side]
            on_foot = weights[:, a] + weights[:, t] > 0.5
            if not on_foot.any():
                raise ValueError(f"{body.source}: no vertex is skinned to foot joints {a}, {t}")
            y = float(verts[on_foot, 1].min())
            sole_y.append(y)
            low = on_foot & (verts[:, 1] < y + SOLE_BAND)
            # The heel is rounded: its back rises off the sole, so look a little higher for it.
            heel_band = on_foot & (verts[:, 1] < y + HEEL_BAND)
            heel[side] = (joints[a, 0], y, verts[heel_band, 2].min())
            toe[side] = (joints[t, 0], y, verts[low, 2].max())
            ball[side] = (joints[t, 0], y, joints[t, 2])
        y = float(np.mean(sole_y))
        heel[:, 1] = ball[:, 1] = toe[:, 1] = y
        parents = np.array(SMPL_PARENTS)
        offsets = joints - np.where(parents[:, None] >= 0, joints[np.maximum(parents, 0)], 0.0)
        return cls(joints=joints, offsets=offsets, heel=heel, ball=ball, toe=toe, sole_y=y)

    @property
    def stand_height(self) -> float:
        """Pelvis height above the ground when standing straight (rest legs), metres."""
        return float(self.joints[0, 1] - self.sole_y)

    @property
    def ankle_height(self) -> float:
        """Ankle joint height above the sole with the foot flat, metres."""
        return float(self.joints[ANKLE[0], 1] - self.sole_y)

    def leg_length(self, side: int) -> float:
        """Hip-to-ankle distance with the knee at :data:`MIN_KNEE_FLEX`, metres."""
        return float(np.linalg.norm(_leg_vector(self, side, np.array(MIN_KNEE_FLEX))))

    def forward_kinematics(
        self, local: np.ndarray, pelvis: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """Global rotations (n, 24, 3, 3) and joint positions (n, 24, 3).

        ``local`` (n, 24, 3, 3) are SMPL local rotations (row 0 the root's global rotation);
        ``pelvis`` (n, 3) is the world position of joint 0.
        """
        n = local.shape[0]
        glob = np.empty_like(local)
        pos = np.empty((n, 24, 3))
        glob[:, 0], pos[:, 0] = local[:, 0], pelvis
        for j in range(1, 24):
            p = SMPL_PARENTS[j]
            glob[:, j] = glob[:, p] @ local[:, j]
            pos[:, j] = pos[:, p] + glob[:, p] @ self.offsets[j]
        return glob, pos

    def sole_points(self, glob: np.ndarray, pos: np.ndarray) -> np.ndarray:
        """World heel, ball and toe-tip points (n, 2, 3, 3): [frame, side, point, xyz]."""
        out = np.empty((*glob.shape[:1], 2, 3, 3))
        for side in (0, 1):
            a, t = ANKLE[side], TOE[side]
            out[:, side, 0] = pos[:, a] + glob[:, a] @ (self.heel[side] - self.joints[a])
            out[:, side, 1] = pos[:, a] + glob[:, a] @ (self.ball[side] - self.joints[a])
            out[:, side, 2] = pos[:, t] + glob[:, t] @ (self.toe[side] - self.joints[t])
        return out


def _leg_vector(rig: BodyRig, side: int, knee_flex: np.ndarray) -> np.ndarray:
    """Hip-to-ankle vector in the hip's rest frame for knee flexion ``knee_flex`` (...,)."""
    o_knee = rig.offsets[KNEE[side]]
    o_ankle = rig.offsets[ANKLE[side]]
    return o_knee + rot_x(knee_flex) @ o_ankle


def _knee_flex_for_length(rig: BodyRig, side: int, length: np.ndarray) -> np.ndarray:
    """Knee flexion giving a hip-to-ankle distance ``length`` (n,), clipped to the knee's range.

    With a = thigh and b = shin in the sagittal (y, z) plane, |a + Rx(κ) b|² is
    |a|² + |b|² + 2 (a_x b_x + |a_yz| |b_yz| cos(κ + δ)), δ the rest angle from a to b.
    """
    a, b = rig.offsets[KNEE[side]], rig.offsets[ANKLE[side]]
    a_yz, b_yz = np.hypot(a[1], a[2]), np.hypot(b[1], b[2])
    delta = _wrap(np.arctan2(b[2], b[1]) - np.arctan2(a[2], a[1]))
    cos_arg = (length**2 - a @ a - b @ b - 2 * a[0] * b[0]) / (2 * a_yz * b_yz)
    kappa = np.arccos(np.clip(cos_arg, -1.0, 1.0)) - delta
    return np.clip(kappa, MIN_KNEE_FLEX, MAX_KNEE_FLEX)


def _wrap(angle: np.ndarray) -> np.ndarray:
    return (angle + np.pi) % (2 * np.pi) - np.pi


def _rotation_between(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Smallest rotations (n, 3, 3) taking unit vectors ``a`` (n, 3) onto ``b`` (n, 3)."""
    axis = np.cross(a, b)
    sin = np.linalg.norm(axis, axis=-1)
    cos = np.einsum("ni,ni->n", a, b)
    return _axis_rotation(axis / np.maximum(sin, 1e-12)[:, None], np.arctan2(sin, cos))


def _axis_rotation(axis: np.ndarray, angle: np.ndarray) -> np.ndarray:
    """Rodrigues: rotations (n, 3, 3) by ``angle`` (n,) about unit ``axis`` (n, 3)."""
    k = np.zeros((axis.shape[0], 3, 3))
    k[:, 0, 1], k[:, 0, 2], k[:, 1, 2] = -axis[:, 2], axis[:, 1], -axis[:, 0]
    k -= np.swapaxes(k, 1, 2)
    s, c = np.sin(angle)[:, None, None], np.cos(angle)[:, None, None]
    return np.eye(3) + s * k + (1.0 - c) * (k @ k)


def _perpendicular(v: np.ndarray, axis: np.ndarray) -> np.ndarray:
    return v - np.einsum("ni,ni->n", v, axis)[:, None] * axis


def solve_leg(
    rig: BodyRig,
    side: int,
    root_rot: np.ndarray,
    pelvis: np.ndarray,
    ankle_target: np.ndarray,
    foot_rot: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Two-bone inverse kinematics of one leg: local hip, knee and ankle rotations (n, 3, 3).

    ``root_rot`` (n, 3, 3) is the root's global rotation, ``pelvis`` (n, 3) its position,
    ``ankle_target`` (n, 3) the wanted world ankle position and ``foot_rot`` (n, 3, 3) the
    wanted global foot orientation. The knee is a hinge bent forward only, by the angle that
    makes the hip–ankle distance right. The hip turns the knee towards the foot's heading
    (``Ry(τ)``, τ limited to ±40°), swings the hip–ankle line onto the target by the smallest
    rotation, then twists about that line so the knee's forward direction stays as close as
    possible to the turned pelvis' forward. A target out of reach is approached along its
    direction. The ankle takes whatever rotation makes the foot match ``foot_rot``.
    """
    hip = pelvis + root_rot @ rig.offsets[HIP[side]]
    d = np.einsum("nji,nj->ni", root_rot, ankle_target - hip)  # target in the pelvis frame
    dist = np.linalg.norm(d, axis=-1)
    reach = rig.leg_length(side) * 0.999
    kappa = _knee_flex_for_length(rig, side, np.minimum(dist, reach))
    foot_fwd = np.einsum("nji,nj->ni", root_rot, foot_rot[:, :, 2])
    tau = np.clip(np.arctan2(foot_fwd[:, 0], foot_fwd[:, 2]), -MAX_HIP_TWIST, MAX_HIP_TWIST)
    turn = rot_y(tau)
    u = np.einsum("nij,nj->ni", turn, _leg_vector(rig, side, kappa))
    u_hat = u / np.linalg.norm(u, axis=-1, keepdims=True)
    d_hat = d / np.maximum(dist, 1e-9)[:, None]
    swing = _rotation_between(u_hat, d_hat)
    forward = turn[:, :, 2]  # the knee's forward direction once turned by τ
    have = _perpendicular(np.einsum("nij,nj->ni", swing, forward), d_hat)
    want = _perpendicular(forward, d_hat)
    psi = np.arctan2(
        np.einsum("ni,ni->n", np.cross(have, want), d_hat), np.einsum("ni,ni->n", have, want)
    )
    hip_rot = _axis_rotation(d_hat, psi) @ swing @ turn
    knee_rot = rot_x(kappa)
    knee_glob = root_rot @ hip_rot @ knee_rot
    ankle_rot = np.swapaxes(knee_glob, -1, -2) @ foot_rot
    return hip_rot, knee_rot, ankle_rot


def reach_height(
    rig: BodyRig,
    side: int,
    root_rot: np.ndarray,
    pelvis_xz: np.ndarray,
    ankle_target: np.ndarray,
) -> np.ndarray:
    """Highest pelvis height (n,) at which the leg still reaches ``ankle_target`` (n, 3).

    ``pelvis_xz`` (n, 2) is the pelvis' horizontal position (x, z). Where even a pelvis at the
    ankle's height cannot reach, the result is the target's height plus the hip offset.
    """
    hip_offset = root_rot @ rig.offsets[HIP[side]]
    dx = ankle_target[:, 0] - pelvis_xz[:, 0] - hip_offset[:, 0]
    dz = ankle_target[:, 2] - pelvis_xz[:, 1] - hip_offset[:, 2]
    horizontal2 = dx**2 + dz**2
    reach = rig.leg_length(side) * 0.995
    vertical = np.sqrt(np.maximum(reach**2 - horizontal2, 0.0))
    return ankle_target[:, 1] - hip_offset[:, 1] + vertical
