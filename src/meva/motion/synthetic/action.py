"""The interface of one action family of the motion generator, and what actions share.

An action is one segment of a clip, its parameters drawn once per segment (``draw``, from a
:class:`DrawContext`). The generator asks it, in this order, for its root ``commands`` (speeds,
turning rate, gait cadence), its footsteps (``plan_steps``) and its ``pose`` (trunk and arm
angles, pelvis height and offset, optional leg overrides). Times are seconds; ``ctx.times`` are
the frames where the segment has a non-zero blend weight, which reach half a transition before
``ctx.start`` and after ``ctx.end``.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Sequence
from dataclasses import dataclass
from typing import ClassVar

import numpy as np
from scipy.interpolate import PchipInterpolator

from meva.geometry.easing import smoothstep
from meva.motion.synthetic.anatomy import PoseChannels
from meva.motion.synthetic.rig import BodyRig
from meva.motion.synthetic.steps import StepPlanner
from meva.motion.synthetic.style import SubjectStyle

# An event (jump, kick, …) keeps this much still standing inside its segment, beyond the
# half-transition blend, so that it starts and ends from the neutral stance.
EVENT_MARGIN = 0.15
CONTINUOUS_SECONDS = (2.5, 4.5)  # drawn length of a continuous action segment


@dataclass(frozen=True)
class DrawContext:
    """What one segment's parameters are drawn from: the clip's random stream ``rng``, the
    subject's ``style``, the wanted ``duration`` (s; None for the family's natural length) and
    the ``transition`` (s) the segment blends over."""

    rng: np.random.Generator
    style: SubjectStyle
    duration: float | None
    transition: float

    def continuous_duration(self) -> float:
        """The wanted duration, else a continuous segment's, drawn from ``CONTINUOUS_SECONDS``."""
        return self.rng.uniform(*CONTINUOUS_SECONDS) if self.duration is None else self.duration

    def side(self, dominant: float) -> int:
        """A side (0 left, 1 right) for a one-armed or one-legged action: the subject's dominant
        one with probability ``dominant``, else the other."""
        style = self.style
        return int(style.dominant if self.rng.uniform() < dominant else 1 - style.dominant)

    def repetitions(self, nominal: float, max_reps: int) -> tuple[int, float, float]:
        """Repetitions of an event of ``nominal`` length that fit the segment.

        Returns (reps, time scale for each repetition, segment duration). With no ``duration``
        the repetitions are drawn (1..max_reps) and the duration follows from them; otherwise
        as many as fit, each stretched by at most 25 % to fill the time.
        """
        pad = 2 * (0.5 * self.transition + EVENT_MARGIN)
        if self.duration is None:
            reps = int(self.rng.integers(1, max_reps + 1))
            return reps, 1.0, reps * nominal + pad
        room = self.duration - pad
        if room < 0.75 * nominal:
            raise ValueError(
                f"duration: {self.duration:.2f} s is too short for one repetition (needs ≥ "
                f"{0.75 * nominal + pad:.2f} s at this subject's tempo)"
            )
        reps = max(1, int(room // nominal))
        scale = float(np.clip(room / (reps * nominal), 0.75, 1.25))
        return reps, scale, self.duration


@dataclass(frozen=True)
class SegmentContext:
    """Where a segment sits in its clip and what it may read.

    ``start``/``end``: the segment's own interval (transitions are centred on them);
    ``times`` (m,): the frames it is evaluated on; ``phase`` (m,): the clip's gait phase there
    (cycles, left heel strike at integers); ``clip_times``/``clip_phase`` (n,): the same over
    the whole clip, and ``clip_duty`` (n,) the blended stance fraction of the gait;
    ``transition``: blend length.
    """

    start: float
    end: float
    times: np.ndarray
    phase: np.ndarray
    clip_times: np.ndarray
    clip_phase: np.ndarray
    clip_duty: np.ndarray
    transition: float
    style: SubjectStyle
    rig: BodyRig

    @property
    def local(self) -> np.ndarray:
        """Frame times relative to ``start`` (negative inside the incoming blend)."""
        return self.times - self.start

    @property
    def active(self) -> tuple[float, float]:
        """Local interval with full weight, minus the event margin: events happen inside it."""
        half = 0.5 * self.transition + EVENT_MARGIN
        return half, max(half, self.end - self.start - half)

    def time_at_phase(self, phase: float) -> float:
        """The clip time at which the gait phase reaches ``phase`` (extrapolated outside)."""
        p, t = self.clip_phase, self.clip_times
        if phase < p[0]:
            return float(t[0] - (p[0] - phase) * (t[1] - t[0]) / (p[1] - p[0]))
        if phase > p[-1]:
            return float(t[-1] + (phase - p[-1]) * (t[-1] - t[-2]) / (p[-1] - p[-2]))
        return float(np.interp(phase, p, t))


@dataclass(frozen=True)
class Commands:
    """Root commands over a segment's frames (m,): ``forward``/``lateral`` speed in the heading
    frame (m/s; lateral positive to the left), ``yaw_rate`` (rad/s, positive turns left),
    gait ``cadence`` (cycles/s) and ``duty`` (the stance fraction of a gait cycle). They are
    blended between segments, so a gait change (walk to run) shortens stances gradually."""

    forward: np.ndarray
    lateral: np.ndarray
    yaw_rate: np.ndarray
    cadence: np.ndarray
    duty: np.ndarray

    @classmethod
    def still(cls, m: int, cadence: float, duty: float = 0.62) -> Commands:
        """Standing in place (the gait phase keeps running at ``cadence``)."""
        zero = np.zeros(m)
        return cls(zero, zero.copy(), zero.copy(), np.full(m, cadence), np.full(m, duty))


@dataclass
class ActionPose:
    """What an action asks of the body over its frames (m).

    ``channels``: trunk and arm angles; ``pelvis_height`` (m,) wanted pelvis height above the
    ground (the legs' reach may lower it); ``offset`` (m, 2) pelvis shift in the heading frame
    (lateral x, forward z); ``leg_weight`` (m, 2) how much each leg follows ``leg_rotations``
    (m, 2, 4, 3, 3) — local hip, knee, ankle, toe — instead of the foot targets.
    """

    channels: PoseChannels
    pelvis_height: np.ndarray
    offset: np.ndarray
    leg_weight: np.ndarray
    leg_rotations: np.ndarray


class Action(ABC):
    """One action family; an instance holds one segment's drawn parameters."""

    name: ClassVar[str]
    # A continuous action (walking, waving, …) can start a clip mid-motion: the generator runs
    # it for a while before the clip's first frame, so feet and arms start in their rhythm.
    continuous: ClassVar[bool] = False
    # A moving action (walking, running, side-stepping) travels: the generator ramps its speed
    # up and down inside the segment, so its own steps carry the body.
    moves: ClassVar[bool] = False

    @classmethod
    @abstractmethod
    def draw(cls, ctx: DrawContext) -> tuple[Action, float]:
        """Draw a segment's parameters; return it and its duration (``ctx.duration`` if given)."""

    def commands(self, ctx: SegmentContext) -> Commands:
        """Root commands; the default stands still."""
        return Commands.still(ctx.times.shape[0], ctx.style.walk_cadence)

    def plan_steps(self, ctx: SegmentContext, planner: StepPlanner) -> None:
        """Add this segment's footsteps; the default steps the feet into a normal stance."""
        planner.settle(ctx.start, width=ctx.style.stance_width)

    @abstractmethod
    def pose(self, ctx: SegmentContext) -> ActionPose:
        """The body's pose over ``ctx.times``."""


def ramp(t: np.ndarray, t0: float, t1: float) -> np.ndarray:
    """Smooth 0 → 1 as ``t`` goes from ``t0`` to ``t1``."""
    return smoothstep((t - t0) / max(t1 - t0, 1e-9))


def window(t: np.ndarray, t0: float, t1: float, rise: float) -> np.ndarray:
    """Smooth plateau: rises over ``rise`` s from ``t0``, falls over ``rise`` s up to ``t1``."""
    return ramp(t, t0, t0 + rise) * (1.0 - ramp(t, t1 - rise, t1))


def keyframes(t: np.ndarray, keys: Sequence[tuple[float, float]]) -> np.ndarray:
    """Shape-preserving (PCHIP) curve through ``keys`` (time, value), held flat outside.

    PCHIP never overshoots the keys, so a joint keyed inside its range stays inside it. The
    curve arrives at the first and last key with zero slope (a flat key is added on each side),
    so holding it flat outside is smooth.
    """
    kt = np.array([k[0] for k in keys], dtype=np.float64)
    kv = np.array([k[1] for k in keys], dtype=np.float64)
    if kt.size < 2 or np.any(np.diff(kt) <= 0):
        raise ValueError(f"keyframes: need ≥ 2 keys at increasing times, got {kt.tolist()}")
    kt = np.concatenate([[kt[0] - 1.0], kt, [kt[-1] + 1.0]])
    kv = np.concatenate([[kv[0]], kv, [kv[-1]]])
    return PchipInterpolator(kt, kv)(np.clip(t, kt[0], kt[-1]))


def neutral_channels(style: SubjectStyle, m: int) -> PoseChannels:
    """The subject's relaxed standing posture (arms hanging, head level) over ``m`` frames."""
    ch = PoseChannels.zeros(m)
    ch.pelvis_pitch[:] = np.radians(3.0)
    ch.spine_flex[:] = style.trunk_lean
    ch.neck_flex[:] = style.head_pitch - style.trunk_lean - np.radians(3.0)
    for side in ("l", "r"):
        getattr(ch, f"collar_elev_{side}")[:] = -style.shoulder_slump
        getattr(ch, f"collar_prot_{side}")[:] = 0.8 * style.shoulder_slump
        getattr(ch, f"sh_elev_{side}")[:] = style.arm_abduction
        getattr(ch, f"sh_flex_{side}")[:] = np.radians(3.0)
        getattr(ch, f"elbow_{side}")[:] = style.elbow_bend
        getattr(ch, f"wrist_{side}")[:] = np.radians(6.0)
    return ch


def standing_pose(ctx: SegmentContext) -> ActionPose:
    """Neutral standing over the segment's frames, knees a little soft."""
    m = ctx.times.shape[0]
    return ActionPose(
        channels=neutral_channels(ctx.style, m),
        pelvis_height=np.full(m, ctx.rig.stand_height - 0.01),
        offset=np.zeros((m, 2)),
        leg_weight=np.zeros((m, 2)),
        leg_rotations=np.broadcast_to(np.eye(3), (m, 2, 4, 3, 3)).copy(),
    )


def side_name(side: int) -> str:
    """Channel suffix of a side: ``"l"`` or ``"r"``."""
    return "lr"[side]
