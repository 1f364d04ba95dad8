"""Whole-body action families of the motion generator: squat, sit-and-stand, kick, jump.

Each is a repeated event keyframed in time (shape-preserving curves, so no overshoot past the
keys) inside its segment, starting and ending in the neutral stance. The legs follow the foot
targets by inverse kinematics while the pelvis is lowered, shifted and tilted; the kick drives
its kicking leg by joint angles instead, and the jump leaves the ground on a ballistic arc.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from meva.motion.synthetic.action import (
    Action,
    ActionPose,
    Commands,
    DrawContext,
    SegmentContext,
    keyframes,
    ramp,
    standing_pose,
    window,
)
from meva.motion.synthetic.anatomy import (
    ANKLE,
    TOE,
    ankle_rotation,
    hip_rotation,
    knee_rotation,
    rot_x,
)
from meva.motion.synthetic.steps import StepPlanner, Swing

GRAVITY = 9.81


class JumpPhases(NamedTuple):
    """Segment-local times (s) of one jump and its take-off speed ``v0`` (m/s)."""

    start: float
    bottom: float
    take_off: float
    land: float
    absorbed: float
    end: float
    v0: float


SQUAT_WIDTH = 1.7  # stance width factor of squats (feet wider than the hips)
SQUAT_TOE_OUT = np.radians(18.0)


def _arm_channels(ch, key: str, value: np.ndarray, weight: np.ndarray) -> None:
    """Blend both arms' channel ``key`` towards ``value`` with ``weight``."""
    for s in "lr":
        chan = getattr(ch, f"{key}_{s}")
        chan[:] = chan + weight * (value - chan)


def _lower(
    pose: ActionPose,
    drop: np.ndarray,
    back: np.ndarray,
    tilt: tuple[float, float, float],
    weight: np.ndarray,
) -> None:
    """Lower the pelvis by ``drop`` (m), move it back by ``back`` (m) and lean the trunk forward
    by ``weight`` × ``tilt`` (pelvis pitch, spine flexion, neck extension keeping the head up;
    rad)."""
    pose.pelvis_height -= drop
    pose.offset[:, 1] -= back
    ch = pose.channels
    ch.pelvis_pitch += tilt[0] * weight
    ch.spine_flex += tilt[1] * weight
    ch.neck_flex -= tilt[2] * weight


@dataclass(frozen=True)
class Squat(Action):
    """Squatting down and up ``reps`` times, ``rep_seconds`` each, feet wide, arms forward for
    balance; the pelvis drops by ``depth`` standing pelvis heights."""

    name = "squat"
    reps: int
    rep_seconds: float
    depth: float

    NOMINAL = 2.2

    @classmethod
    def draw(cls, ctx: DrawContext) -> tuple[Action, float]:
        style = ctx.style
        nominal = cls.NOMINAL / style.tempo
        reps, scale, d = ctx.repetitions(nominal, max_reps=3)
        depth = style.squat_depth * ctx.rng.uniform(0.85, 1.1)
        return cls(reps=reps, rep_seconds=nominal * scale, depth=depth), d

    def plan_steps(self, ctx: SegmentContext, planner: StepPlanner) -> None:
        planner.settle(ctx.start, width=SQUAT_WIDTH, toe_out=SQUAT_TOE_OUT)

    def pose(self, ctx: SegmentContext) -> ActionPose:
        pose = standing_pose(ctx)
        ch, t = pose.channels, ctx.local
        t0 = ctx.active[0]
        keys = [(t0, 0.0)]
        for k in range(self.reps):
            a, r = t0 + k * self.rep_seconds, self.rep_seconds
            keys += [(a + 0.45 * r, 1.0), (a + 0.55 * r, 1.0), (a + r, 0.0)]
        depth = keyframes(t, keys)
        drop = self.depth * ctx.rig.stand_height
        tilt = (np.radians(28.0), np.radians(12.0), np.radians(30.0))
        _lower(pose, drop * depth, 0.5 * drop * depth, tilt, depth)
        _arm_channels(ch, "sh_flex", np.radians(80.0), depth)
        _arm_channels(ch, "elbow", np.radians(12.0), depth)
        return pose


# The pelvis drop, the hips' shift back and the trunk's lean while sitting: (fraction of the
# sitting down, value there), value while seated, (fraction of the standing up, value there).
# The hips go back before they go down; standing up, the trunk leans first, then lifts.
_SIT_CURVES = (
    ((0.3, 0.15), 1.0, (0.4, 0.92)),
    ((0.6, 0.8), 1.0, (0.45, 0.85)),
    ((0.65, 1.0), 0.25, (0.4, 1.1)),
)


@dataclass(frozen=True)
class SitStand(Action):
    """Sitting down on an (invisible) chair, resting, and standing up again, over
    ``down_seconds``, ``seated_seconds`` and ``up_seconds``; the seat is ``seat`` standing pelvis
    heights high."""

    name = "sit_stand"
    down_seconds: float
    seated_seconds: float
    up_seconds: float
    seat: float

    @classmethod
    def draw(cls, ctx: DrawContext) -> tuple[Action, float]:
        rng, style = ctx.rng, ctx.style
        down = rng.uniform(1.0, 1.5) / style.tempo
        up = rng.uniform(1.0, 1.4) / style.tempo
        seated = rng.uniform(0.6, 1.5)
        _, scale, d = ctx.repetitions(down + up + seated, max_reps=1)
        return cls(down * scale, seated * scale, up * scale, rng.uniform(0.55, 0.62)), d

    def _times(self, ctx: SegmentContext) -> tuple[float, float, float, float]:
        """Local times: sitting down starts, seated, standing up starts, standing again."""
        a = ctx.active[0]
        b = a + self.down_seconds
        c = b + self.seated_seconds
        return a, b, c, c + self.up_seconds

    def _curve(
        self,
        t: np.ndarray,
        times: tuple[float, float, float, float],
        down: tuple[float, float],
        hold: float,
        up: tuple[float, float],
    ) -> np.ndarray:
        """A 0 → ``hold`` (seated) → 0 curve through (fraction of the way, value) ``down`` while
        sitting down and ``up`` while standing up."""
        a, b, c, e = times
        down_key = (a + down[0] * self.down_seconds, down[1])
        up_key = (c + up[0] * self.up_seconds, up[1])
        return keyframes(t, [(a, 0.0), down_key, (b, hold), (c, hold), up_key, (e, 0.0)])

    def pose(self, ctx: SegmentContext) -> ActionPose:
        pose = standing_pose(ctx)
        ch, t, rig = pose.channels, ctx.local, ctx.rig
        times = self._times(ctx)
        height, shift, lean = (self._curve(t, times, *keys) for keys in _SIT_CURVES)
        a, b, c, e = times
        seated = keyframes(t, [(a, 0.0), (b, 1.0), (c, 1.0), (e, 0.0)])
        seat_drop = rig.stand_height * (1.0 - self.seat)
        back = 0.85 * float(np.linalg.norm(rig.offsets[4]))  # about a thigh length
        tilt = (np.radians(22.0), np.radians(18.0), np.radians(25.0))
        _lower(pose, seat_drop * height, back * shift, tilt, lean)
        _arm_channels(ch, "sh_flex", np.radians(30.0), seated)
        _arm_channels(ch, "elbow", np.radians(55.0), seated)
        return pose


@dataclass(frozen=True)
class Kick(Action):
    """Front kicks with one leg: weight onto the other leg, chamber, snap, re-chamber, down.

    ``reps`` kicks of ``rep_seconds`` with leg ``side`` (0 left, 1 right), the hip flexing up to
    ``height`` (rad); the arms held up in a ``guard``, or else out to the sides.
    """

    name = "kick"
    side: int
    reps: int
    rep_seconds: float
    height: float
    guard: bool

    NOMINAL = 1.5
    SHIFT = 0.3  # seconds to move the weight over the standing leg
    # One kick's hip flexion (× height) and knee flexion (°) over its lift-to-land time (0 to 1).
    HIP_KEYS = ((0.0, 0.0), (0.35, 0.8), (0.48, 1.0), (0.6, 0.95), (1.0, 0.0))
    KNEE_KEYS = ((0.0, 5.0), (0.3, 100.0), (0.46, 8.0), (0.56, 12.0), (0.72, 95.0), (1.0, 5.0))

    @classmethod
    def draw(cls, ctx: DrawContext) -> tuple[Action, float]:
        rng, style = ctx.rng, ctx.style
        nominal = cls.NOMINAL / style.tempo
        reps, scale, d = ctx.repetitions(nominal, max_reps=2)
        side = ctx.side(0.8)
        height = np.radians(rng.uniform(55.0, 85.0)) * min(style.amplitude, 1.05)
        return cls(side, reps, nominal * scale, float(height), bool(rng.uniform() < 0.5)), d

    def _kick_window(self, ctx: SegmentContext, k: int) -> tuple[float, float]:
        """Local (lift, land) times of kick ``k``."""
        a = ctx.active[0] + k * self.rep_seconds + self.SHIFT
        return a, a + self.rep_seconds - 2 * self.SHIFT

    def plan_steps(self, ctx: SegmentContext, planner: StepPlanner) -> None:
        planner.settle(ctx.start, width=ctx.style.stance_width)
        for k in range(self.reps):
            lift, land = self._kick_window(ctx, k)
            here = planner.current(self.side)
            planner.step(
                self.side,
                ctx.start + lift,
                ctx.start + land,
                (here.x, here.z, here.yaw),
                Swing(0.08),
            )

    def _curves(self, ctx: SegmentContext) -> tuple[np.ndarray, ...]:
        """Over the segment's frames, summed over the kicks: hip flexion, knee flexion and ankle
        point of the kicking leg (rad), how much it follows them, and the weight shift."""
        t, t0 = ctx.local, ctx.active[0]
        m = t.shape[0]
        hip_flex, knee, ankle, weight = np.zeros(m), np.zeros(m), np.zeros(m), np.zeros(m)
        shift = np.zeros(m)
        for k in range(self.reps):
            a, b = self._kick_window(ctx, k)
            d = b - a
            u = np.clip((t - a) / d, 0.0, 1.0)
            inside = (t >= a) & (t <= b)
            hip_flex += self.height * keyframes(u, self.HIP_KEYS) * inside
            knee += np.radians(1.0) * keyframes(u, self.KNEE_KEYS) * inside
            ankle += np.radians(25.0) * window(t, a + 0.2 * d, b - 0.35 * d, 0.12 * d)
            weight += window(t, a, b, 0.12 * d)
            shift += window(
                t, t0 + k * self.rep_seconds, t0 + (k + 1) * self.rep_seconds, self.SHIFT
            )
        return hip_flex, knee, ankle, weight, shift

    def pose(self, ctx: SegmentContext) -> ActionPose:
        pose = standing_pose(ctx)
        ch = pose.channels
        hip_flex, knee, ankle, weight, shift = self._curves(ctx)
        sign = 1.0 if self.side == 0 else -1.0
        stance_x = abs(ctx.rig.joints[ANKLE[0], 0]) * ctx.style.stance_width
        pose.offset[:, 0] = -sign * 0.85 * stance_x * shift
        ch.pelvis_roll += sign * np.radians(3.0) * shift
        ch.pelvis_pitch -= np.radians(10.0) * ankle / np.radians(25.0)
        ch.spine_flex -= np.radians(6.0) * ankle / np.radians(25.0)
        pose.pelvis_height -= 0.03 * shift
        if self.guard:
            _arm_channels(ch, "sh_flex", np.radians(45.0), shift)
            _arm_channels(ch, "elbow", np.radians(100.0), shift)
        else:
            _arm_channels(ch, "sh_elev", np.radians(40.0), shift)
            _arm_channels(ch, "elbow", np.radians(30.0), shift)
        legs = pose.leg_rotations
        legs[:, self.side, 0] = hip_rotation(
            self.side, hip_flex, np.radians(4.0) * weight, 0.0 * weight
        )
        legs[:, self.side, 1] = knee_rotation(knee)
        # Keep the foot near level (foot pitch = −hip flex + knee + ankle), then point it.
        level = np.clip(hip_flex - knee, np.radians(-20.0), np.radians(20.0))
        legs[:, self.side, 2] = ankle_rotation(level + ankle)
        pose.leg_weight[:, self.side] = weight
        return pose


@dataclass(frozen=True)
class Jump(Action):
    """Counter-movement jumps, on the spot or forward: crouch with the arms back, push off on
    the toes with an arm swing, ballistic flight with tucked legs, land on the toes, absorb."""

    name = "jump"
    reps: int
    height: float  # flight apex above take-off, m
    distance: float  # forward travel per jump, m
    crouch: float  # pelvis drop before take-off, m
    absorb: float  # pelvis drop after landing, m
    crouch_seconds: float
    recover_seconds: float

    PUSH_PITCH = np.radians(35.0)
    LAND_PITCH = np.radians(20.0)

    @classmethod
    def draw(cls, ctx: DrawContext) -> tuple[Action, float]:
        rng, style = ctx.rng, ctx.style
        height = style.jump_height * rng.uniform(0.85, 1.1)
        crouch, absorb = rng.uniform(0.15, 0.25), rng.uniform(0.1, 0.18)
        crouch_s, recover_s = 0.5 / style.tempo, 0.6 / style.tempo
        v0 = np.sqrt(2 * GRAVITY * height)
        nominal = crouch_s + 2 * (crouch + 0.07) / v0 + 2 * v0 / GRAVITY
        nominal += 2 * (0.07 + absorb) / v0 + recover_s
        reps, scale, d = ctx.repetitions(nominal, max_reps=2)
        distance = rng.uniform(0.2, 0.7) if rng.uniform() < 0.5 else 0.0
        return cls(reps, height, distance, crouch, absorb, crouch_s * scale, recover_s * scale), d

    def _toe_rise(self, ctx: SegmentContext) -> float:
        """How much the ankle rises when the foot pitches ``PUSH_PITCH`` about the toe joint."""
        rel = ctx.rig.joints[ANKLE[0]] - ctx.rig.joints[TOE[0]]
        return float((rot_x(self.PUSH_PITCH) @ rel)[1] - rel[1])

    def _timeline(self, ctx: SegmentContext) -> list[JumpPhases]:
        """The phases of each jump, in segment-local seconds."""
        v0 = float(np.sqrt(2 * GRAVITY * self.height))
        rise = self._toe_rise(ctx)
        out, start = [], ctx.active[0]
        for _ in range(self.reps):
            bottom = start + self.crouch_seconds
            take_off = bottom + 2 * (self.crouch + rise) / v0
            land = take_off + 2 * v0 / GRAVITY
            absorbed = land + 2 * (rise + self.absorb) / v0
            end = absorbed + self.recover_seconds
            out.append(JumpPhases(start, bottom, take_off, land, absorbed, end, v0))
            start = end
        return out

    def commands(self, ctx: SegmentContext) -> Commands:
        cmd = Commands.still(ctx.times.shape[0], ctx.style.walk_cadence)
        for j in self._timeline(ctx):
            if self.distance > 0:
                # Forward speed in a raised-cosine bump from mid-push to mid-absorb.
                s, e = 0.5 * (j.bottom + j.take_off), 0.5 * (j.land + j.absorbed)
                u = np.clip((ctx.local - s) / (e - s), 0.0, 1.0)
                cmd.forward[:] += self.distance / (e - s) * (1 - np.cos(2 * np.pi * u))
        return cmd

    def plan_steps(self, ctx: SegmentContext, planner: StepPlanner) -> None:
        planner.settle(ctx.start, width=ctx.style.stance_width)
        for j in self._timeline(ctx):
            for side in (0, 1):
                footprint = planner.nominal(side, ctx.start + j.absorbed, ctx.style.stance_width)
                planner.step(
                    side,
                    ctx.start + j.take_off,
                    ctx.start + j.land,
                    footprint,
                    Swing(0.12, follow_pelvis=True),
                    pitch_out=self.PUSH_PITCH,
                    rise_out=0.8 * (j.take_off - j.bottom),
                    pitch_in=self.LAND_PITCH,
                    settle_in=0.7 * (j.absorbed - j.land),
                )

    def _pelvis_rise(self, j: JumpPhases, t: np.ndarray, rise: float) -> np.ndarray:
        """Pelvis height change (m) over one jump: eased crouch, push-off at constant
        acceleration up to take-off speed ``v0``, ballistic flight, constant braking on
        landing, eased recovery; the height and its rate are continuous throughout."""
        crouch = -self.crouch * ramp(t, j.start, j.bottom)
        push = -self.crouch + 0.5 * j.v0 / (j.take_off - j.bottom) * (t - j.bottom) ** 2
        flight = rise + j.v0 * (t - j.take_off) - 0.5 * GRAVITY * (t - j.take_off) ** 2
        brake = j.v0 / (j.absorbed - j.land)
        landing = rise - j.v0 * (t - j.land) + 0.5 * brake * (t - j.land) ** 2
        recover = -self.absorb * (1.0 - ramp(t, j.absorbed, j.end))
        phases = [t < j.bottom, t < j.take_off, t < j.land, t < j.absorbed, t < j.end]
        return np.select(phases, [crouch, push, flight, landing, recover], 0.0)

    def pose(self, ctx: SegmentContext) -> ActionPose:
        pose = standing_pose(ctx)
        ch, t = pose.channels, ctx.local
        rise = self._toe_rise(ctx)
        height = np.zeros_like(t)
        arms = np.zeros_like(t)
        bend = np.zeros_like(t)
        for j in self._timeline(ctx):
            inside = (t >= j.start) & (t < j.end)
            height += np.where(inside, self._pelvis_rise(j, t, rise), 0.0)
            back = j.start + 0.7 * (j.bottom - j.start)  # the arms swing forward before the bottom
            arm_keys = [
                (j.start, 0.0),
                (back, -1.0),
                (j.take_off, 1.8),
                (j.land, 1.5),
                (j.absorbed, 0.8),
                (j.end, 0.0),
            ]
            arms += keyframes(t, arm_keys) * inside
            bend_keys = [
                (j.start, 0.0),
                (j.bottom, 1.0),
                (j.take_off, -0.2),
                (j.land, 0.0),
                (j.absorbed, 0.7),
                (j.end, 0.0),
            ]
            bend += keyframes(t, bend_keys) * inside
        pose.pelvis_height += height
        for s in "lr":
            getattr(ch, f"sh_flex_{s}")[:] += np.radians(45.0) * arms
            getattr(ch, f"elbow_{s}")[:] += np.radians(15.0) * np.abs(arms)
        ch.pelvis_pitch += np.radians(22.0) * bend
        ch.spine_flex += np.radians(18.0) * bend
        ch.neck_flex -= np.radians(25.0) * np.maximum(bend, 0.0)
        pose.offset[:, 1] -= 0.12 * np.maximum(bend, 0.0)
        return pose


__all__ = ["Jump", "JumpPhases", "Kick", "SitStand", "Squat"]
