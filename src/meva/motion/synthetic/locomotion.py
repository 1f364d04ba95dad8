"""Stepping action families of the motion generator: walk, run, side-step, turn in place.

All four share one gait engine: the clip's gait phase (cycles, left heel strike at integers,
the right foot half a cycle later) decides when each foot lifts (at phase ``duty``) and lands
(at the next integer), and each landing footprint is placed under the hip at the root pose of
that stance's middle, so the planted foot stays still in the world while the root moves on.
The root speed, turning rate and cadence are the action's commands.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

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
    pitch ``pitch_out`` over the last ``rise_fraction`` of the stance; stance ``width``."""

    duty: float
    lift: float
    pitch_in: float
    settle_in: float
    pitch_out: float
    rise_fraction: float
    width: float
    under_hip: float = 0.5


def plan_gait(
    ctx: SegmentContext, planner: StepPlanner, gait: GaitSteps, t_from: float, t_to: float
) -> None:
    """Add the phase-timed steps of both feet whose lift-off falls in [``t_from``, ``t_to``).

    A foot lands at each integer phase (the right foot half a cycle later) and lifts when the
    clip's blended duty has elapsed — or earlier, once the root has passed the footprint by
    ``BEHIND_REACH`` pelvis heights (speeding up must not leave a foot stretched behind). Each
    footprint is placed under the hip at ``under_hip`` of the stance.
    """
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
            if done:
                placed_at = mid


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
class Walk(Action):
    """Walking forward, straight or along a gentle curve (``turn_rate`` rad/s).

    ``pace`` scales the subject's usual speed; cadence and stride each grow with its square root.
    """

    name = "walk"
    continuous = True
    moves = True
    pace: float
    turn_rate: float

    GAIT = GaitSteps(
        duty=0.62,
        lift=0.0,
        pitch_in=np.radians(-14.0),
        settle_in=0.1,
        pitch_out=np.radians(55.0),
        rise_fraction=0.45,
        width=0.9,
        under_hip=0.4,
    )

    @classmethod
    def draw(cls, ctx: DrawContext) -> tuple[Action, float]:
        d, rng = ctx.continuous_duration(), ctx.rng
        turn = np.radians(rng.uniform(-25.0, 25.0)) if rng.uniform() < 0.6 else 0.0
        return cls(pace=rng.uniform(0.8, 1.15), turn_rate=turn), d

    def cadence(self, style: SubjectStyle) -> float:
        """Gait cycles per second."""
        return style.walk_cadence * np.sqrt(self.pace)

    def speed(self, ctx: SegmentContext) -> float:
        """Forward speed, m/s: stride (scaled by the body) times cadence."""
        stride = ctx.style.walk_stride * np.sqrt(self.pace) * ctx.rig.stand_height
        return stride * self.cadence(ctx.style)

    def commands(self, ctx: SegmentContext) -> Commands:
        m = ctx.times.shape[0]
        return Commands(
            np.full(m, self.speed(ctx)),
            np.zeros(m),
            np.full(m, self.turn_rate),
            np.full(m, self.cadence(ctx.style)),
            np.full(m, self.GAIT.duty),
        )

    def plan_steps(self, ctx: SegmentContext, planner: StepPlanner) -> None:
        gait = replace(
            self.GAIT, lift=ctx.style.step_height, width=self.GAIT.width * ctx.style.stance_width
        )
        plan_gait(ctx, planner, gait, ctx.start - 0.25 * ctx.transition, ctx.end)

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


@dataclass(frozen=True)
class Run(Action):
    """Running forward: flight phases, bent elbows, forward lean (``pace`` as for walking)."""

    name = "run"
    continuous = True
    moves = True
    pace: float
    turn_rate: float

    GAIT = GaitSteps(
        duty=0.36,
        lift=0.2,
        pitch_in=np.radians(-4.0),
        settle_in=0.05,
        pitch_out=np.radians(40.0),
        rise_fraction=0.45,
        width=0.7,
        under_hip=0.4,
    )

    @classmethod
    def draw(cls, ctx: DrawContext) -> tuple[Action, float]:
        d, rng = ctx.continuous_duration(), ctx.rng
        turn = np.radians(rng.uniform(-20.0, 20.0)) if rng.uniform() < 0.4 else 0.0
        return cls(pace=rng.uniform(0.85, 1.15), turn_rate=turn), d

    def cadence(self, style: SubjectStyle) -> float:
        """Gait cycles per second."""
        return style.run_cadence * self.pace**0.3

    def speed(self, ctx: SegmentContext) -> float:
        """Forward speed, m/s."""
        stride = ctx.style.run_stride * self.pace**0.7 * ctx.rig.stand_height
        return stride * self.cadence(ctx.style)

    def commands(self, ctx: SegmentContext) -> Commands:
        m = ctx.times.shape[0]
        return Commands(
            np.full(m, self.speed(ctx)),
            np.zeros(m),
            np.full(m, self.turn_rate),
            np.full(m, self.cadence(ctx.style)),
            np.full(m, self.GAIT.duty),
        )

    def plan_steps(self, ctx: SegmentContext, planner: StepPlanner) -> None:
        gait = replace(self.GAIT, width=self.GAIT.width * ctx.style.stance_width)
        plan_gait(ctx, planner, gait, ctx.start - 0.25 * ctx.transition, ctx.end)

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
        bounce = np.cos(4 * np.pi * (ctx.phase - 0.5 * self.GAIT.duty))
        pose.pelvis_height[:] = ctx.rig.stand_height - 0.06 - 0.035 * bounce
        pose.offset[:, 0] = 0.4 * style.pelvis_sway * np.cos(2 * np.pi * (ctx.phase - 0.18))
        return pose


@dataclass(frozen=True)
class SideStep(Action):
    """Stepping sideways (``direction`` +1 to the left, −1 to the right)."""

    name = "side_step"
    continuous = True
    moves = True
    DUTY = 0.66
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
            np.full(m, self.DUTY),
        )

    def plan_steps(self, ctx: SegmentContext, planner: StepPlanner) -> None:
        gait = GaitSteps(
            duty=self.DUTY,
            lift=0.05,
            pitch_in=0.0,
            settle_in=0.0,
            pitch_out=np.radians(12.0),
            rise_fraction=0.3,
            width=1.15 * ctx.style.stance_width,
        )
        plan_gait(ctx, planner, gait, ctx.start - 0.25 * ctx.transition, ctx.end)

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
    """Turning on the spot by ``angle`` (rad, positive to the left) with small steps."""

    name = "turn"
    angle: float
    turn_seconds: float

    RAMP = 0.35  # seconds to reach and to leave the full turning rate
    DUTY = 0.6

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
            np.zeros(m), np.zeros(m), rate, np.full(m, 1.0 * ctx.style.tempo), np.full(m, self.DUTY)
        )

    def plan_steps(self, ctx: SegmentContext, planner: StepPlanner) -> None:
        t0 = ctx.start + 0.5 * ctx.transition + 0.15
        gait = GaitSteps(
            duty=self.DUTY,
            lift=0.05,
            pitch_in=0.0,
            settle_in=0.0,
            pitch_out=np.radians(10.0),
            rise_fraction=0.3,
            width=ctx.style.stance_width,
        )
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
