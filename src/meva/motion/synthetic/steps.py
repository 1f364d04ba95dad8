"""Footstep planning and foot trajectories for the motion generator.

Each foot alternates between *supports* (planted on the ground at a fixed world footprint) and
*swings* (in the air between two footprints). Actions add steps through :class:`StepPlanner`;
:func:`foot_trajectories` then turns the plan into per-frame ankle targets and foot orientations,
which the leg inverse kinematics follows. Because a planted foot's target never moves in the
world, the stance foot does not skate, whatever the root does.

A footprint is the world (x, z) of the ankle when the foot is flat, plus the foot's heading
(yaw about +Y). While planted, the foot may pitch about the heel (``pitch`` < 0, toes up, as at
heel strike) or about the toe joint (``pitch`` > 0, heel up, as at push-off, the toes bending
to stay flat); the point it pivots on stays where it is.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from meva.geometry.easing import smoothstep
from meva.motion.synthetic.anatomy import ANKLE, TOE, rot_x, rot_y
from meva.motion.synthetic.rig import BodyRig

MIN_SUPPORT = 0.12  # seconds a foot stays planted before it may lift again
_EPS = 1e-3  # seconds, for one-sided velocities at the ends of a support


@dataclass
class Support:
    """A foot planted from ``t0`` to ``t1`` (seconds) at footprint (``x``, ``z``, ``yaw``).

    ``pitch_in`` (rad) is the foot's pitch at touch-down, easing to flat over ``settle_in``
    seconds; ``pitch_out`` the pitch reached at lift-off, rising over the last ``rise_out``
    seconds.
    """

    t0: float
    t1: float
    x: float
    z: float
    yaw: float
    pitch_in: float = 0.0
    settle_in: float = 0.0
    pitch_out: float = 0.0
    rise_out: float = 0.0


@dataclass(frozen=True)
class Swing:
    """The flight of a foot between two supports: peak ``lift`` (metres above the straight
    path); with ``follow_pelvis`` the foot also rises and falls with the pelvis (jumps)."""

    lift: float
    follow_pelvis: bool = False


@dataclass(frozen=True)
class RootPath:
    """The root's planned horizontal path: ``times`` (n,) s, ``x``/``z`` (n,) m, ``heading``
    (n,) rad, unwrapped (the body faces (sin h, 0, cos h))."""

    times: np.ndarray
    x: np.ndarray
    z: np.ndarray
    heading: np.ndarray

    @property
    def distance(self) -> np.ndarray:
        """Distance travelled (n,) along the path since its first frame, metres."""
        step = np.hypot(np.diff(self.x), np.diff(self.z))
        return np.concatenate([[0.0], np.cumsum(step)])

    def at(self, t: float) -> tuple[float, float, float]:
        """(x, z, heading) at time ``t``, held constant outside the path."""
        return (
            float(np.interp(t, self.times, self.x)),
            float(np.interp(t, self.times, self.z)),
            float(np.interp(t, self.times, self.heading)),
        )


class StepPlanner:
    """Builds the footstep plan of one clip, support by support, for both feet.

    Both feet start planted at their nominal stance at the path's first frame.
    """

    def __init__(self, rig: BodyRig, path: RootPath, toe_out: float) -> None:
        self.rig = rig
        self.path = path
        self.toe_out = toe_out
        self.supports: tuple[list[Support], list[Support]] = ([], [])
        self.swings: tuple[list[Swing], list[Swing]] = ([], [])
        for side in (0, 1):
            x, z, yaw = self.nominal(side, float(path.times[0]))
            self.supports[side].append(Support(-np.inf, np.inf, x, z, yaw))

    def nominal(
        self, side: int, t: float, width: float = 1.0, toe_out: float | None = None
    ) -> tuple[float, float, float]:
        """Footprint of ``side`` under its hip at the root pose of time ``t``.

        ``width`` scales the rest lateral distance of the ankle; ``toe_out`` (rad, default the
        subject's) turns the foot outwards.
        """
        x, z, heading = self.path.at(t)
        ankle = self.rig.joints[ANKLE[side]] - self.rig.joints[0]
        local = np.array([ankle[0] * width, 0.0, ankle[2]])
        world = rot_y(heading) @ local
        out = self.toe_out if toe_out is None else toe_out
        return x + world[0], z + world[2], heading + (out if side == 0 else -out)

    def current(self, side: int) -> Support:
        """The foot's last support (still open, ``t1`` = inf)."""
        return self.supports[side][-1]

    def can_lift(self, side: int, t_lift: float) -> bool:
        """Whether ``side`` may lift at ``t_lift`` (planted long enough since touch-down)."""
        return t_lift >= self.current(side).t0 + MIN_SUPPORT

    def step(
        self,
        side: int,
        t_lift: float,
        t_land: float,
        footprint: tuple[float, float, float],
        swing: Swing,
        pitch_out: float = 0.0,
        rise_out: float = 0.0,
        pitch_in: float = 0.0,
        settle_in: float = 0.0,
    ) -> bool:
        """Lift ``side`` at ``t_lift`` and plant it at ``footprint`` at ``t_land``.

        Returns False (and changes nothing) when the foot cannot lift then.
        """
        if t_land <= t_lift:
            raise ValueError(f"step: t_land ({t_land}) must come after t_lift ({t_lift})")
        if not self.can_lift(side, t_lift):
            return False
        cur = self.current(side)
        cur.t1, cur.pitch_out = t_lift, pitch_out
        # The push-off rise must not overlap the touch-down ease of the same support.
        cur.rise_out = min(rise_out, max(0.0, 0.9 * (t_lift - cur.t0 - cur.settle_in)))
        self.supports[side].append(Support(t_land, np.inf, *footprint, pitch_in, settle_in))
        self.swings[side].append(swing)
        return True

    def settle(
        self,
        t: float,
        width: float = 1.0,
        toe_out: float | None = None,
        lift: float = 0.06,
        duration: float = 0.45,
        tolerance: float = 0.05,
    ) -> float:
        """Step each foot that is off its nominal footprint (by ``tolerance`` m or 10°) there.

        The farther foot goes first, the other after it has landed. Returns the time both feet
        are planted.
        """
        order = []
        for side in (0, 1):
            want = self.nominal(side, t + duration, width, toe_out)
            cur = self.current(side)
            off = np.hypot(want[0] - cur.x, want[1] - cur.z)
            turn = abs(want[2] - cur.yaw)
            if off > tolerance or turn > np.radians(10.0):
                order.append((off + 0.2 * turn, side))
        ready = max(t, self.current(0).t0, self.current(1).t0)
        for _, side in sorted(order, reverse=True):
            t_lift = max(ready, self.current(side).t0 + MIN_SUPPORT)
            land = t_lift + duration
            want = self.nominal(side, land, width, toe_out)
            self.step(side, t_lift, land, want, Swing(lift))
            ready = land + 0.05
        return ready


@dataclass(frozen=True)
class FootTargets:
    """Per-frame foot targets for both feet: ``ankle`` (n, 2, 3) world ankle positions,
    ``rotation`` (n, 2, 3, 3) global foot orientations, ``toe_flex`` (n, 2) toe-joint plantar
    angle (rad), ``contact`` (n, 2) whether the foot is planted, ``airborne`` (n, 2) whether it
    is in a swing that follows the pelvis (a jump's flight)."""

    ankle: np.ndarray
    rotation: np.ndarray
    toe_flex: np.ndarray
    contact: np.ndarray
    airborne: np.ndarray


def _support_pitch(sup: Support, t: np.ndarray) -> np.ndarray:
    """Foot pitch (rad) during a support: touch-down pitch easing to flat, push-off rise.

    Both ease in and out (zero pitch rate at touch-down and lift-off), so the swing that
    follows starts and ends without a jerk.
    """
    pitch = np.zeros_like(t)
    if sup.settle_in > 0 and sup.pitch_in != 0:
        pitch += sup.pitch_in * (1.0 - smoothstep((t - sup.t0) / sup.settle_in))
    if sup.rise_out > 0 and sup.pitch_out != 0:
        pitch += sup.pitch_out * smoothstep((t - (sup.t1 - sup.rise_out)) / sup.rise_out)
    return pitch


def _swing_pitch(start: float, end: float, s: np.ndarray) -> np.ndarray:
    """Foot pitch over a swing (s in [0, 1]): the push-off pitch is released in the first 40 %,
    the touch-down pitch is taken in the last half (toes clear the ground in between)."""
    return start * (1.0 - smoothstep(s / 0.4)) + end * smoothstep((s - 0.5) / 0.5)


def _support_ankle(rig: BodyRig, side: int, sup: Support, t: np.ndarray) -> np.ndarray:
    """World ankle positions (m, 3) of a planted foot at times ``t`` (m,).

    Toes up, the foot turns about the heel's sole point; heel up, about the toe joint (the
    toes stay flat on the ground, bent at that joint).
    """
    pitch = _support_pitch(sup, t)
    a = rig.joints[ANKLE[side]]
    heel_rel, ball_rel = rig.heel[side] - a, rig.joints[TOE[side]] - a
    pivot_rel = np.where((pitch < 0)[:, None], heel_rel, ball_rel)  # (m, 3)
    yaw = rot_y(np.full_like(t, sup.yaw))
    flat_ankle = np.array([sup.x, rig.ankle_height, sup.z])
    pivot = flat_ankle + np.einsum("mij,mj->mi", yaw, pivot_rel)
    return pivot - np.einsum("mij,mj->mi", yaw @ rot_x(pitch), pivot_rel)


def _hermite(p0, v0, p1, v1, s, duration):
    s2, s3 = s * s, s * s * s
    h00, h10, h01, h11 = 2 * s3 - 3 * s2 + 1, s3 - 2 * s2 + s, -2 * s3 + 3 * s2, s3 - s2
    return h00 * p0 + h10 * duration * v0 + h01 * p1 + h11 * duration * v1


def _lift_profile(s: np.ndarray) -> np.ndarray:
    """Swing clearance shape: 0 at both ends with zero slope, peak 1 at 40 % of the swing."""
    return s**2 * (1.0 - s) ** 3 / (0.4**2 * 0.6**3)


def foot_trajectories(
    rig: BodyRig, planner: StepPlanner, times: np.ndarray, pelvis_height: np.ndarray
) -> FootTargets:
    """Per-frame foot targets from the plan; ``pelvis_height`` (n,) drives following swings."""
    n = times.shape[0]
    ankle = np.zeros((n, 2, 3))
    pitch = np.zeros((n, 2))
    yaw = np.zeros((n, 2))
    toe = np.zeros((n, 2))
    contact = np.zeros((n, 2), dtype=bool)
    airborne = np.zeros((n, 2), dtype=bool)
    for side in (0, 1):
        sups, swings = planner.supports[side], planner.swings[side]
        for sup in sups:
            m = (times >= sup.t0) & (times <= sup.t1)
            if m.any():
                ankle[m, side] = _support_ankle(rig, side, sup, times[m])
                p = _support_pitch(sup, times[m])
                pitch[m, side], yaw[m, side] = p, sup.yaw
                toe[m, side] = -np.maximum(p, 0.0)
                contact[m, side] = True
        for a, b, swing in zip(sups[:-1], sups[1:], swings, strict=True):
            m = (times > a.t1) & (times < b.t0)
            if not m.any():
                continue
            t, dur = times[m], b.t0 - a.t1
            s = (t - a.t1) / dur
            t_a, t_b = np.array([a.t1 - _EPS, a.t1]), np.array([b.t0, b.t0 + _EPS])
            pa, pb = _support_ankle(rig, side, a, t_a), _support_ankle(rig, side, b, t_b)
            ra, rb = _support_pitch(a, t_a), _support_pitch(b, t_b)
            va, vb = (pa[1] - pa[0]) / _EPS, (pb[1] - pb[0]) / _EPS
            path = _hermite(pa[1], va, pb[0], vb, s[:, None], dur)
            path[:, 1] += swing.lift * _lift_profile(s)
            if swing.follow_pelvis:
                airborne[m, side] = True
                h0, h1 = np.interp([a.t1, b.t0], times, pelvis_height)
                path[:, 1] += np.interp(t, times, pelvis_height) - ((1 - s) * h0 + s * h1)
            ankle[m, side] = path
            pitch[m, side] = _swing_pitch(float(ra[1]), float(rb[0]), s)
            turn = (b.yaw - a.yaw + np.pi) % (2 * np.pi) - np.pi
            # smoothstep(s), multiplied in this order (the data's bits depend on it)
            yaw[m, side] = a.yaw + turn * s * s * (3 - 2 * s)
            toe[m, side] = -max(ra[1], 0.0) * (1.0 - smoothstep(s / 0.3))
    rotation = rot_y(yaw) @ rot_x(pitch)
    return FootTargets(ankle, rotation, toe, contact, airborne)
