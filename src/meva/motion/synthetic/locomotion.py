"""Stepping action families of the motion generator: walk, run, side-step, turn in place.

All four share one gait engine: the clip's gait phase (cycles, left heel strike at integers,
the right foot half a cycle later) decides when each foot lifts (at phase ``duty``) and lands
(at the next integer), and each landing footprint is placed under the hip at the root pose of
that stance's middle, so the planted foot stays still in the world while the root moves on.
The root speed, turning rate and cadence are the action's commands.
"""

from __future__ import annotations

from abc import abstractmethod
from dataclasses import dataclass, replace
from typing import ClassVar

import numpy as np

from meva.motion.synthetic.action import (
    Action,
    ActionPose,
    Commands,
    DrawContext,
    SegmentContext,
    standing_pose,
    window,
)
from meva.motion.synthetic.steps import MIN_SUPPORT, StepPlanner, Swing
from meva.motion.synthetic.style import SubjectStyle

STANCE_REACH = 1.0  # longest stance travel, in standing pelvis heights
BEHIND_REACH = 0.45  # furthest a planted foot trails the hip, in standing pelvis heights


@dataclass(frozen=True)
class GaitSteps:
    """Footstep shape of a gait: stance fraction ``duty``; swing ``lift`` (m); heel-strike
    pitch ``pitch_in`` (rad, negative = toes up) easing flat over ``settle_in`` s; push-off
    pitch ``pitch_out`` over the last ``rise_fraction`` of the stance; stance ``width``; each
    footprint under the hip at ``under_hip`` of its stance."""

    duty: float
    lift: float
    pitch_in: float
    settle_in: float
    pitch_out: float
    rise_fraction: float
    width: float
    under_hip: float = 0.5


# Each stepping family's footsteps, in GaitSteps' order: duty, lift (m; walking: the subject's
# step height), pitch_in, settle_in (s), pitch_out, rise_fraction, width (× the subject's stance
# width), under_hip (footprint under the hip at this fraction of the stance).
GAITS = {
    "walk": GaitSteps(0.62, 0.0, np.radians(-14.0), 0.1, np.radians(55.0), 0.45, 0.9, 0.4),
    "run": GaitSteps(0.36, 0.2, np.radians(-4.0), 0.05, np.radians(40.0), 0.45, 0.7, 0.4),
    "side_step": GaitSteps(0.66, 0.05, 0.0, 0.0, np.radians(12.0), 0.3, 1.15),
    "turn": GaitSteps(0.6, 0.05, 0.0, 0.0, np.radians(10.0), 0.3, 1.0),
}


def subject_steps(family: str, ctx: SegmentContext) -> GaitSteps:
    """``family``'s footsteps for the segment's subject (its stance width scaled by theirs)."""
    gait = GAITS[family]
    return replace(gait, width=gait.width * ctx.style.stance_width)


def plan_gait(
    ctx: SegmentContext,
    planner: StepPlanner,
    gait: GaitSteps,
    t_from: float | None = None,
    t_to: float | None = None,
) -> None:
    """Add the phase-timed steps of both feet whose lift-off falls in [``t_from``, ``t_to``)
    (default: from a quarter transition before the segment's start to its end).

    A foot lands at each integer phase (the right foot half a cycle later) and lifts when the
    clip's blended duty has elapsed — or earlier, once the root has passed the footprint by
    ``BEHIND_REACH`` pelvis heights (speeding up must not leave a foot stretched behind). Each
    footprint is placed under the hip at ``under_hip`` of the stance.
    """
    t_from = ctx.start - 0.25 * ctx.transition if t_from is None else t_from
    t_to = ctx.end if t_to is None else t_to
    phase_from = float(np.interp(t_from, ctx.clip_times, ctx.clip_phase))
    phase_to = float(np.interp(t_to, ctx.clip_times, ctx.clip_phase))
    rate = np.gradient(ctx.clip_phase, ctx.clip_times)
    travel = planner.path.distance
    behind = BEHIND_REACH * ctx.rig.stand_height
    for side, shift in ((0, 0.0), (1, 0.5)):
        placed_at = max(planner.current(side).t0, ctx.clip_times[0])
        for cycle in range(int(np.floor(phase_from)) - 1, int(np.ceil(phase_to)) + 2):
            landed = ctx.time_at_phase(cycle - shift)
            duty = float(np.interp(landed, ctx.clip_times, ctx.clip_duty))
            t_lift = ctx.time_at_phase(cycle + duty - shift)
            t_land = ctx.time_at_phase(cycle + 1 - shift)
            if not t_from <= t_lift < t_to or t_land <= t_lift:
                continue
            gone = float(np.interp(placed_at, ctx.clip_times, travel)) + behind
            if gone < travel[-1]:
                t_lift = min(t_lift, float(np.interp(gone, travel, ctx.clip_times)))
            t_lift = max(t_lift, planner.current(side).t0 + MIN_SUPPORT)
            if t_land <= t_lift + 0.05:
                continue
            mid = _gait_step(ctx, planner, gait, side, t_lift, t_land, rate)
            if mid is not None:
                placed_at = mid


def _gait_step(
    ctx: SegmentContext,
    planner: StepPlanner,
    gait: GaitSteps,
    side: int,
    t_lift: float,
    t_land: float,
    rate: np.ndarray,
) -> float | None:
    """Step ``side`` from ``t_lift`` to ``t_land`` onto its footprint under the hip at
    ``under_hip`` of the coming stance (the gait phase advancing at ``rate`` (n,) cycles/s).

    Returns the time the footprint is placed for, or None when the foot could not lift.
    """
    cadence = float(np.interp(t_land, ctx.clip_times, rate))
    duty = float(np.interp(t_land, ctx.clip_times, ctx.clip_duty))
    stance = duty / max(cadence, 1e-3)
    mid = t_land + gait.under_hip * stance
    previous = t_lift - planner.current(side).t0
    done = planner.step(
        side,
        t_lift,
        t_land,
        planner.nominal(side, mid, gait.width),
        Swing(gait.lift),
        pitch_out=gait.pitch_out,
        rise_out=gait.rise_fraction * min(previous, stance),
        pitch_in=gait.pitch_in,
        settle_in=min(gait.settle_in, 0.3 * stance),
    )
    return mid if done else None


def _gait_upper_body(
    ctx: SegmentContext, swing: float, elbow: float, elbow_swing: float, turn: float
) -> ActionPose:
    """Standing pose plus arm swing opposite to the legs and pelvis/thorax counter-rotation."""
    pose = standing_pose(ctx)
    ch = pose.channels
    c = np.cos(2 * np.pi * ctx.phase)  # +1 at left heel strike: left leg forward
    ch.sh_flex_l += -swing * c
    ch.sh_flex_r += swing * c
    ch.elbow_l[:] = elbow + elbow_swing * 0.5 * (1.0 - c)  # more bent while swung forward
    ch.elbow_r[:] = elbow + elbow_swing * 0.5 * (1.0 + c)
    ch.pelvis_yaw += -turn * c
    ch.spine_twist += 1.5 * turn * c
    ch.neck_twist += -0.5 * turn * c
    ch.pelvis_roll += np.radians(3.0) * np.cos(2 * np.pi * (ctx.phase - 0.15))
    return pose


@dataclass(frozen=True)
class _ForwardGait(Action):
    """Walking or running forward, straight or along a gentle curve (``turn_rate`` rad/s);
    ``pace`` scales the subject's usual speed.

    A subclass (not itself decorated: it adds no fields) names its family and gives its
    ``PACE`` range, how often it curves (``TURN_CHANCE``) and at most how fast (``MAX_TURN``,
    °/s), and its cadence and speed.
    """

    continuous = True
    moves = True
    pace: float
    turn_rate: float

    PACE: ClassVar[tuple[float, float]]
    TURN_CHANCE: ClassVar[float]
    MAX_TURN: ClassVar[float]

    @classmethod
    def draw(cls, ctx: DrawContext) -> tuple[Action, float]:
        d, rng = ctx.continuous_duration(), ctx.rng
        curves = rng.uniform() < cls.TURN_CHANCE
        turn = np.radians(rng.uniform(-cls.MAX_TURN, cls.MAX_TURN)) if curves else 0.0
        return cls(pace=rng.uniform(*cls.PACE), turn_rate=turn), d

    @abstractmethod
    def cadence(self, style: SubjectStyle) -> float:
        """Gait cycles per second."""

    @abstractmethod
    def speed(self, ctx: SegmentContext) -> float:
        """Forward speed, m/s: stride (scaled by the body) times cadence."""

    def commands(self, ctx: SegmentContext) -> Commands:
        m = ctx.times.shape[0]
        return Commands(
            np.full(m, self.speed(ctx)),
            np.zeros(m),
            np.full(m, self.turn_rate),
            np.full(m, self.cadence(ctx.style)),
            np.full(m, GAITS[self.name].duty),
        )

    def plan_steps(self, ctx: SegmentContext, planner: StepPlanner) -> None:
        plan_gait(ctx, planner, subject_steps(self.name, ctx))


class Walk(_ForwardGait):
    """Walking forward: heel strike and toe-off, arm swing, pelvis sway; cadence and stride
    each grow with the square root of ``pace``."""

    name = "walk"
    PACE = (0.8, 1.15)
    TURN_CHANCE = 0.6
    MAX_TURN = 25.0

    def cadence(self, style: SubjectStyle) -> float:
        return style.walk_cadence * np.sqrt(self.pace)

    def speed(self, ctx: SegmentContext) -> float:
        stride = ctx.style.walk_stride * np.sqrt(self.pace) * ctx.rig.stand_height
        return stride * self.cadence(ctx.style)

    def plan_steps(self, ctx: SegmentContext, planner: StepPlanner) -> None:
        gait = replace(subject_steps(self.name, ctx), lift=ctx.style.step_height)
        plan_gait(ctx, planner, gait)

    def pose(self, ctx: SegmentContext) -> ActionPose:
        style = ctx.style
        pose = _gait_upper_body(
            ctx,
            style.arm_swing * self.pace,
            style.elbow_bend,
            0.6 * style.arm_swing,
            style.pelvis_turn,
        )
        pose.channels.spine_flex += np.radians(2.0) * self.speed(ctx)
        pose.offset[:, 0] = style.pelvis_sway * np.cos(2 * np.pi * (ctx.phase - 0.3))
        pose.pelvis_height[:] = ctx.rig.stand_height - 0.03
        return pose


class Run(_ForwardGait):
    """Running forward: flight phases, bent elbows, forward lean."""

    name = "run"
    PACE = (0.85, 1.15)
    TURN_CHANCE = 0.4
    MAX_TURN = 20.0

    def cadence(self, style: SubjectStyle) -> float:
        return style.run_cadence * self.pace**0.3

    def speed(self, ctx: SegmentContext) -> float:
        stride = ctx.style.run_stride * self.pace**0.7 * ctx.rig.stand_height
        return stride * self.cadence(ctx.style)

    def pose(self, ctx: SegmentContext) -> ActionPose:
        style = ctx.style
        pose = _gait_upper_body(
            ctx, 1.7 * style.arm_swing, np.radians(85.0), np.radians(15.0), 1.3 * style.pelvis_turn
        )
        ch = pose.channels
        ch.spine_flex += np.radians(7.0)
        ch.pelvis_pitch += np.radians(4.0)
        ch.neck_flex -= np.radians(9.0)
        ch.sh_flex_l += np.radians(10.0)
        ch.sh_flex_r += np.radians(10.0)
        # Lowest at mid-stance (phase duty/2 and duty/2 + 0.5), highest in flight.
        bounce = np.cos(4 * np.pi * (ctx.phase - 0.5 * GAITS[self.name].duty))
        pose.pelvis_height[:] = ctx.rig.stand_height - 0.06 - 0.035 * bounce
        pose.offset[:, 0] = 0.4 * style.pelvis_sway * np.cos(2 * np.pi * (ctx.phase - 0.18))
        return pose


@dataclass(frozen=True)
class SideStep(Action):
    """Stepping sideways at ``speed`` (m/s), ``direction`` +1 to the left, −1 to the right."""

    name = "side_step"
    continuous = True
    moves = True
    speed: float
    direction: float

    @classmethod
    def draw(cls, ctx: DrawContext) -> tuple[Action, float]:
        d, rng = ctx.continuous_duration(), ctx.rng
        return cls(speed=rng.uniform(0.3, 0.55), direction=float(rng.choice([-1.0, 1.0]))), d

    def commands(self, ctx: SegmentContext) -> Commands:
        m = ctx.times.shape[0]
        return Commands(
            np.zeros(m),
            np.full(m, self.direction * self.speed),
            np.zeros(m),
            np.full(m, 1.05 * ctx.style.walk_cadence),
            np.full(m, GAITS[self.name].duty),
        )

    def plan_steps(self, ctx: SegmentContext, planner: StepPlanner) -> None:
        plan_gait(ctx, planner, subject_steps(self.name, ctx))

    def pose(self, ctx: SegmentContext) -> ActionPose:
        pose = standing_pose(ctx)
        ch = pose.channels
        ch.sh_elev_l += np.radians(10.0)
        ch.sh_elev_r += np.radians(10.0)
        ch.elbow_l += np.radians(20.0)
        ch.elbow_r += np.radians(20.0)
        ch.pelvis_roll += np.radians(2.5) * np.cos(2 * np.pi * (ctx.phase - 0.2))
        ch.neck_twist += self.direction * np.radians(10.0)
        pose.pelvis_height[:] = ctx.rig.stand_height - 0.03
        return pose


@dataclass(frozen=True)
class Turn(Action):
    """Turning on the spot by ``angle`` (rad, positive to the left) with small steps, the turn
    itself lasting ``turn_seconds``."""

    name = "turn"
    angle: float
    turn_seconds: float

    RAMP = 0.35  # seconds to reach and to leave the full turning rate

    @classmethod
    def draw(cls, ctx: DrawContext) -> tuple[Action, float]:
        rng, duration = ctx.rng, ctx.duration
        angle = np.radians(rng.uniform(95.0, 180.0)) * rng.choice([-1.0, 1.0])
        pad = ctx.transition + 0.3
        if duration is None:
            turn_seconds = abs(angle) / np.radians(rng.uniform(75.0, 110.0)) / ctx.style.tempo
            duration = turn_seconds + pad
        else:
            turn_seconds = duration - pad
            if turn_seconds < 0.8:
                raise ValueError(
                    f"duration: {duration:.2f} s is too short to turn (needs ≥ {0.8 + pad:.2f} s)"
                )
        return cls(angle=float(angle), turn_seconds=float(turn_seconds)), float(duration)

    def _profile(self, ctx: SegmentContext, t: np.ndarray) -> np.ndarray:
        t0 = 0.5 * ctx.transition + 0.15
        return window(t, t0, t0 + self.turn_seconds, self.RAMP)

    def commands(self, ctx: SegmentContext) -> Commands:
        m = ctx.times.shape[0]
        # Rate = angle × window / ∫window, integrated on a fine grid so the turn is exact.
        fine = np.linspace(-1.0, ctx.end - ctx.start + 1.0, 4001)
        area = np.trapezoid(self._profile(ctx, fine), fine)
        rate = self.angle * self._profile(ctx, ctx.local) / area
        return Commands(
            np.zeros(m),
            np.zeros(m),
            rate,
            np.full(m, 1.0 * ctx.style.tempo),
            np.full(m, GAITS[self.name].duty),
        )

    def plan_steps(self, ctx: SegmentContext, planner: StepPlanner) -> None:
        t0 = ctx.start + 0.5 * ctx.transition + 0.15
        gait = subject_steps(self.name, ctx)
        plan_gait(ctx, planner, gait, t0 - 0.1, t0 + self.turn_seconds - 0.2)

    def pose(self, ctx: SegmentContext) -> ActionPose:
        pose = standing_pose(ctx)
        lead = np.sign(self.angle) * np.radians(18.0) * self._profile(ctx, ctx.local + 0.2)
        pose.channels.neck_twist += lead
        pose.channels.spine_twist += 0.4 * lead
        pose.channels.elbow_l += np.radians(10.0)
        pose.channels.elbow_r += np.radians(10.0)
        pose.pelvis_height[:] = ctx.rig.stand_height - 0.02
        return pose


__all__ = ["Run", "SideStep", "Turn", "Walk"]
