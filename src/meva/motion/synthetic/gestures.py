"""Standing action families of the motion generator that move mostly the arms and trunk:
idle standing, waving, reaching, arm circles. The feet stay planted (a settling step first if
the previous action left them elsewhere)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from meva.motion.synthetic.action import (
    Action,
    ActionPose,
    DrawContext,
    SegmentContext,
    keyframes,
    side_name,
    standing_pose,
    window,
)

RAISE_SECONDS = 0.55  # time to lift the arm into a gesture and to lower it again


@dataclass(frozen=True)
class Idle(Action):
    """Standing: slow weight shifts, looking around, breathing.

    The pelvis shifts sideways by up to ``sway`` (m) at ``sway_hz``, the head turns by up to
    ``look`` (rad) at ``look_hz``; ``phase0`` (rad) sets where both cycles start.
    """

    name = "idle"
    continuous = True
    sway_hz: float
    sway: float
    look_hz: float
    look: float
    phase0: float

    @classmethod
    def draw(cls, ctx: DrawContext) -> tuple[Action, float]:
        d, rng = ctx.continuous_duration(), ctx.rng
        return cls(
            sway_hz=rng.uniform(0.15, 0.3),
            sway=rng.uniform(0.015, 0.04),
            look_hz=rng.uniform(0.08, 0.2),
            look=np.radians(rng.uniform(10.0, 35.0)),
            phase0=rng.uniform(0.0, 2 * np.pi),
        ), d

    def pose(self, ctx: SegmentContext) -> ActionPose:
        pose = standing_pose(ctx)
        t, ch = ctx.times, pose.channels
        shift = self.sway * np.sin(2 * np.pi * self.sway_hz * t + self.phase0)
        pose.offset[:, 0] = shift
        ch.pelvis_roll += 2.5 * shift  # the unloaded hip drops
        ch.spine_lateral -= 1.5 * shift
        ch.neck_twist += self.look * np.sin(2 * np.pi * self.look_hz * t + 2 * self.phase0)
        ch.spine_flex += np.radians(1.0) * np.sin(2 * np.pi * 0.25 * t)
        for side in (0, 1):
            swing = np.radians(3.0) * np.sin(2 * np.pi * 0.3 * t + side + self.phase0)
            getattr(ch, f"sh_flex_{side_name(side)}")[:] += swing
        return pose


@dataclass(frozen=True)
class Wave(Action):
    """Waving, usually with the dominant hand: forearm up and rocking (``overhead``: the whole
    arm up). ``side`` is the waving arm (0 left, 1 right), rocking at ``hz`` by ``size`` (rad)."""

    name = "wave"
    continuous = True
    side: int
    overhead: bool
    hz: float
    size: float

    @classmethod
    def draw(cls, ctx: DrawContext) -> tuple[Action, float]:
        d, rng, style = ctx.continuous_duration(), ctx.rng, ctx.style
        return cls(
            side=ctx.side(0.85),
            overhead=bool(rng.uniform() < 0.35),
            hz=rng.uniform(1.4, 2.4) * style.tempo,
            size=np.radians(rng.uniform(15.0, 28.0)) * style.amplitude,
        ), d

    def pose(self, ctx: SegmentContext) -> ActionPose:
        pose = standing_pose(ctx)
        ch, s = pose.channels, side_name(self.side)
        t0, t1 = ctx.active
        up = window(ctx.local, t0, t1, RAISE_SECONDS)
        rock = np.sin(2 * np.pi * self.hz * (ctx.local - t0)) * window(ctx.local, t0, t1, 1.2)
        sign = 1.0 if self.side == 0 else -1.0
        if self.overhead:
            target = {
                "sh_elev": np.radians(150.0),
                "sh_flex": np.radians(15.0),
                "sh_twist": np.radians(10.0),
                "elbow": np.radians(20.0),
            }
            extra = {"sh_elev": 0.8 * self.size * rock, "wrist": 0.5 * self.size * rock}
        else:
            target = {
                "sh_elev": np.radians(100.0),
                "sh_flex": np.radians(25.0),
                "sh_twist": np.radians(75.0),
                "elbow": np.radians(85.0),
            }
            extra = {"sh_twist": self.size * rock, "wrist": 0.6 * self.size * rock}
        for key, value in target.items():
            chan = getattr(ch, f"{key}_{s}")
            chan[:] = chan + up * (value - chan) + up * extra.get(key, 0.0)
        wrist = getattr(ch, f"wrist_{s}")
        wrist += up * extra["wrist"]
        ch.collar_elev_l[:] += np.radians(8.0) * up * (self.side == 0)
        ch.collar_elev_r[:] += np.radians(8.0) * up * (self.side == 1)
        ch.spine_lateral -= sign * np.radians(3.0) * up
        ch.neck_twist += sign * np.radians(8.0) * up
        return pose


_REACH_TARGETS = {
    # direction: shoulder flex, elevation, twist (°), elbow (°), spine flex (°), pelvis drop (m)
    "forward": (85.0, 12.0, 0.0, 8.0, 6.0, 0.0),
    "up": (160.0, 15.0, -60.0, 8.0, -4.0, 0.0),  # the upper arm turns in as it goes overhead
    "side": (10.0, 90.0, 0.0, 8.0, 2.0, 0.0),
    "low": (55.0, 8.0, 0.0, 5.0, 45.0, 0.07),
}


@dataclass(frozen=True)
class Reach(Action):
    """Reaching out with one arm and back, once per entry of ``directions`` (forward, up, to the
    side or low) with the arm in ``sides`` (0 left, 1 right), each reach ``rep_seconds`` long."""

    name = "reach"
    directions: tuple[str, ...]
    sides: tuple[int, ...]
    rep_seconds: float

    NOMINAL = 2.0  # seconds per reach at tempo 1

    @classmethod
    def draw(cls, ctx: DrawContext) -> tuple[Action, float]:
        rng, style = ctx.rng, ctx.style
        nominal = cls.NOMINAL / style.tempo
        reps, scale, d = ctx.repetitions(nominal, max_reps=2)
        names = tuple(rng.choice(list(_REACH_TARGETS), size=reps))
        sides = tuple(ctx.side(0.7) for _ in range(reps))
        return cls(directions=names, sides=sides, rep_seconds=nominal * scale), d

    def pose(self, ctx: SegmentContext) -> ActionPose:
        pose = standing_pose(ctx)
        ch, t = pose.channels, ctx.local
        t0 = ctx.active[0]
        for k, (direction, side) in enumerate(zip(self.directions, self.sides, strict=True)):
            a = t0 + k * self.rep_seconds
            r = self.rep_seconds
            w = keyframes(t, [(a, 0.0), (a + 0.38 * r, 1.0), (a + 0.6 * r, 1.0), (a + r, 0.0)])
            flex, elev, twist, elbow, spine, drop = _REACH_TARGETS[direction]
            s = side_name(side)
            targets = (("sh_flex", flex), ("sh_elev", elev), ("sh_twist", twist), ("elbow", elbow))
            for key, value in targets:
                chan = getattr(ch, f"{key}_{s}")
                chan[:] = chan + w * (np.radians(value) - chan)
            getattr(ch, f"collar_prot_{s}")[:] += np.radians(10.0) * w
            ch.spine_flex += np.radians(spine) * w
            ch.pelvis_pitch += np.radians(0.4 * spine) * w
            ch.neck_flex -= np.radians(0.6 * spine) * w
            sign = 1.0 if side == 0 else -1.0
            ch.spine_lateral += sign * np.radians(6.0 if direction == "side" else 0.0) * w
            ch.spine_twist += sign * np.radians(-8.0 if direction == "forward" else 0.0) * w
            pose.pelvis_height -= drop * w
            pose.offset[:, 1] -= 0.6 * drop * w
        return pose


@dataclass(frozen=True)
class ArmCircles(Action):
    """Arms out to the sides drawing circles: ``both`` arms or the ``side`` one, ``hz`` circles
    per second of ``radius`` (rad), ``direction`` ±1 forwards or backwards."""

    name = "arm_circles"
    continuous = True
    both: bool
    side: int
    hz: float
    radius: float
    direction: float

    @classmethod
    def draw(cls, ctx: DrawContext) -> tuple[Action, float]:
        d, rng, style = ctx.continuous_duration(), ctx.rng, ctx.style
        return cls(
            both=bool(rng.uniform() < 0.7),
            side=style.dominant,
            hz=rng.uniform(0.7, 1.2) * style.tempo,
            radius=np.radians(rng.uniform(18.0, 32.0)) * style.amplitude,
            direction=float(rng.choice([-1.0, 1.0])),
        ), d

    def pose(self, ctx: SegmentContext) -> ActionPose:
        pose = standing_pose(ctx)
        ch, t = pose.channels, ctx.local
        t0, t1 = ctx.active
        up = window(t, t0, t1, RAISE_SECONDS + 0.15)
        circle = window(t, t0, t1, RAISE_SECONDS + 0.6)
        angle = 2 * np.pi * self.hz * (t - t0) * self.direction
        for side in (0, 1) if self.both else (self.side,):
            s = side_name(side)
            elev, flex = getattr(ch, f"sh_elev_{s}"), getattr(ch, f"sh_flex_{s}")
            elev[:] = elev + up * (np.radians(85.0) - elev) + circle * self.radius * np.cos(angle)
            flex[:] = flex + up * (np.radians(5.0) - flex) + circle * self.radius * np.sin(angle)
            elbow = getattr(ch, f"elbow_{s}")
            elbow[:] = elbow + up * (np.radians(6.0) - elbow)
        return pose


__all__ = ["ArmCircles", "Idle", "Reach", "Wave"]
