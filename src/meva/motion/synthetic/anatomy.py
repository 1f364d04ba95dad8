"""Anatomical joint angles → SMPL local joint rotations, for the procedural motion generator.

SMPL's local axes coincide with the world axes in the rest T-pose (+Y up, facing +Z, +X to the
body's left; arms along ±X, legs along −Y). Every function here takes angles in radians as arrays
of one shape ``S`` and returns rotation matrices ``S + (3, 3)`` (column vectors, ``R @ x``).
``side`` is ``0`` for the left and ``1`` for the right joint; right-side rotations are the mirror
images of the left ones (angles about Y and Z negated), so one anatomical angle means the same
movement on both sides. The sign conventions, checked with forward kinematics in the tests:

============  ==========================================================================
joint         positive angle means
============  ==========================================================================
pelvis        ``yaw`` turns the body to its left; ``pitch`` tilts the trunk forward;
              ``roll`` raises the left hip
spine, neck   ``flex`` bends forward; ``lateral`` bends to the left; ``twist`` turns left
collar        ``elevation`` shrugs the shoulder up; ``protraction`` moves it forward
shoulder      ``elevation`` raises the arm sideways from hanging (0) through the T-pose
              (π/2) to overhead (π); ``flex`` then swings it forward; ``twist`` is external
              rotation about the upper arm
elbow         ``flex`` bends the forearm forward/up (0 = straight; never negative)
wrist         ``flex`` bends the hand towards the palm
hip           ``flex`` swings the thigh forward; ``abduction`` moves it outwards;
              ``rotation`` turns the knee outwards
knee          ``flex`` bends the shin backwards (0 = straight; never negative)
ankle, toes   ``plantar`` points the foot (toes) down
============  ==========================================================================
"""

from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np

LEFT, RIGHT = 0, 1
# Joint indices of the SMPL-24 tree, per side (left, right).
HIP, KNEE, ANKLE, TOE = (1, 2), (4, 5), (7, 8), (10, 11)
COLLAR, SHOULDER, ELBOW, WRIST = (13, 14), (16, 17), (18, 19), (20, 21)
SPINE = (3, 6, 9)
NECK, HEAD = 12, 15
LEG_JOINTS = (*HIP, *KNEE, *ANKLE, *TOE)
# Share of a spine bend taken by spine1, spine2, spine3 (sums to 1).
SPINE_SHARES = (0.35, 0.30, 0.35)
NECK_SHARE = 0.5  # the rest of a neck bend happens at the head joint


def _side_sign(side: int) -> float:
    if side not in (LEFT, RIGHT):
        raise ValueError(f"side: expected 0 (left) or 1 (right), got {side!r}")
    return 1.0 if side == LEFT else -1.0


def rot_x(angle: np.ndarray | float) -> np.ndarray:
    """Rotation about +X by ``angle`` (radians): shape ``angle.shape + (3, 3)``."""
    a = np.asarray(angle, dtype=np.float64)
    c, s = np.cos(a), np.sin(a)
    one, zero = np.ones_like(a), np.zeros_like(a)
    return np.stack([one, zero, zero, zero, c, -s, zero, s, c], axis=-1).reshape((*a.shape, 3, 3))


def rot_y(angle: np.ndarray | float) -> np.ndarray:
    """Rotation about +Y by ``angle`` (radians): shape ``angle.shape + (3, 3)``."""
    a = np.asarray(angle, dtype=np.float64)
    c, s = np.cos(a), np.sin(a)
    one, zero = np.ones_like(a), np.zeros_like(a)
    return np.stack([c, zero, s, zero, one, zero, -s, zero, c], axis=-1).reshape((*a.shape, 3, 3))


def rot_z(angle: np.ndarray | float) -> np.ndarray:
    """Rotation about +Z by ``angle`` (radians): shape ``angle.shape + (3, 3)``."""
    a = np.asarray(angle, dtype=np.float64)
    c, s = np.cos(a), np.sin(a)
    one, zero = np.ones_like(a), np.zeros_like(a)
    return np.stack([c, -s, zero, s, c, zero, zero, zero, one], axis=-1).reshape((*a.shape, 3, 3))


def pelvis_rotation(yaw: np.ndarray, pitch: np.ndarray, roll: np.ndarray) -> np.ndarray:
    """Pelvis orientation relative to the heading frame: ``Ry(yaw) Rx(pitch) Rz(roll)``."""
    return rot_y(yaw) @ rot_x(pitch) @ rot_z(roll)


def trunk_rotation(flex: np.ndarray, lateral: np.ndarray, twist: np.ndarray) -> np.ndarray:
    """One trunk/neck joint: ``Rx(flex) Rz(−lateral) Ry(twist)``."""
    return rot_x(flex) @ rot_z(-np.asarray(lateral)) @ rot_y(twist)


def collar_rotation(side: int, elevation: np.ndarray, protraction: np.ndarray) -> np.ndarray:
    """Collar (sterno-clavicular) joint: shrug up, then forward."""
    s = _side_sign(side)
    return rot_z(s * np.asarray(elevation)) @ rot_y(-s * np.asarray(protraction))


def shoulder_rotation(
    side: int, flex: np.ndarray, elevation: np.ndarray, twist: np.ndarray
) -> np.ndarray:
    """Shoulder: ``Rx(−flex) Rz(±(elevation − π/2)) Rx(−twist)`` (T-pose at elevation π/2)."""
    s = _side_sign(side)
    return (
        rot_x(-np.asarray(flex))
        @ rot_z(s * (np.asarray(elevation) - 0.5 * np.pi))
        @ rot_x(-np.asarray(twist))
    )


def elbow_rotation(side: int, flex: np.ndarray) -> np.ndarray:
    """Elbow hinge about the local Y axis (the arm lies along ±X in the rest pose)."""
    return rot_y(-_side_sign(side) * np.asarray(flex))


def wrist_rotation(side: int, flex: np.ndarray) -> np.ndarray:
    """Wrist flexion towards the palm (the palm faces −Y in the rest pose)."""
    return rot_z(-_side_sign(side) * np.asarray(flex))


def hip_rotation(
    side: int, flex: np.ndarray, abduction: np.ndarray, rotation: np.ndarray
) -> np.ndarray:
    """Hip: ``Rz(±abduction) Rx(−flex) Ry(±rotation)`` (the knee plane turns with rotation)."""
    s = _side_sign(side)
    return (
        rot_z(s * np.asarray(abduction))
        @ rot_x(-np.asarray(flex))
        @ rot_y(s * np.asarray(rotation))
    )


def knee_rotation(flex: np.ndarray) -> np.ndarray:
    """Knee hinge: ``Rx(flex)``, positive bends the shin backwards."""
    return rot_x(flex)


def ankle_rotation(plantar: np.ndarray) -> np.ndarray:
    """Ankle (and toe) hinge: ``Rx(plantar)``, positive points the toes down."""
    return rot_x(plantar)


@dataclass(slots=True)
class PoseChannels:
    """Anatomical angles of the pelvis and upper body over n frames, radians, each (n,).

    ``slots`` makes a misspelt channel an AttributeError. Suffixes ``_l``/``_r`` name the side.
    Leg angles are not here: the legs are solved by inverse kinematics from foot targets.
    """

    pelvis_yaw: np.ndarray
    pelvis_pitch: np.ndarray
    pelvis_roll: np.ndarray
    spine_flex: np.ndarray
    spine_lateral: np.ndarray
    spine_twist: np.ndarray
    neck_flex: np.ndarray
    neck_lateral: np.ndarray
    neck_twist: np.ndarray
    collar_elev_l: np.ndarray
    collar_elev_r: np.ndarray
    collar_prot_l: np.ndarray
    collar_prot_r: np.ndarray
    sh_flex_l: np.ndarray
    sh_flex_r: np.ndarray
    sh_elev_l: np.ndarray
    sh_elev_r: np.ndarray
    sh_twist_l: np.ndarray
    sh_twist_r: np.ndarray
    elbow_l: np.ndarray
    elbow_r: np.ndarray
    wrist_l: np.ndarray
    wrist_r: np.ndarray

    @classmethod
    def zeros(cls, n: int) -> PoseChannels:
        """All channels zero over ``n`` frames (the T-pose arms, upright trunk)."""
        return cls(**{f.name: np.zeros(n) for f in fields(cls)})

    def names(self) -> tuple[str, ...]:
        """Channel names, in declaration order."""
        return tuple(f.name for f in fields(self))

    def blend_into(self, out: PoseChannels, weight: np.ndarray, frames: np.ndarray) -> None:
        """Add ``weight`` (m,) times these channels (m frames) into ``out`` at ``frames`` (m,)."""
        for name in self.names():
            getattr(out, name)[frames] += weight * getattr(self, name)

    def to_rotations(self) -> tuple[np.ndarray, np.ndarray]:
        """Pelvis rotation relative to the heading (n, 3, 3) and local rotations (n, 24, 3, 3).

        Leg joints (hips, knees, ankles, toes) are left as the identity.
        """
        n = self.pelvis_yaw.shape[0]
        local = np.broadcast_to(np.eye(3), (n, 24, 3, 3)).copy()
        pelvis = pelvis_rotation(self.pelvis_yaw, self.pelvis_pitch, self.pelvis_roll)
        for joint, share in zip(SPINE, SPINE_SHARES, strict=True):
            local[:, joint] = trunk_rotation(
                share * self.spine_flex, share * self.spine_lateral, share * self.spine_twist
            )
        neck = trunk_rotation(
            NECK_SHARE * self.neck_flex,
            NECK_SHARE * self.neck_lateral,
            NECK_SHARE * self.neck_twist,
        )
        local[:, NECK] = neck
        local[:, HEAD] = neck  # the other half of the neck bend
        per_side = (
            (
                self.collar_elev_l,
                self.collar_prot_l,
                self.sh_flex_l,
                self.sh_elev_l,
                self.sh_twist_l,
                self.elbow_l,
                self.wrist_l,
            ),
            (
                self.collar_elev_r,
                self.collar_prot_r,
                self.sh_flex_r,
                self.sh_elev_r,
                self.sh_twist_r,
                self.elbow_r,
                self.wrist_r,
            ),
        )
        for side, (c_elev, c_prot, flex, elev, twist, elbow, wrist) in enumerate(per_side):
            local[:, COLLAR[side]] = collar_rotation(side, c_elev, c_prot)
            local[:, SHOULDER[side]] = shoulder_rotation(side, flex, elev, twist)
            local[:, ELBOW[side]] = elbow_rotation(side, elbow)
            local[:, WRIST[side]] = wrist_rotation(side, wrist)
        return pelvis, local
