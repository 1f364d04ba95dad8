"""One clip from a schedule of action segments: blending, root path, legs, ground.

A schedule is a list of (action, duration) performed by one synthetic subject
(:class:`~meva.motion.synthetic.style.SubjectStyle`). Consecutive segments cross-fade over
``transition`` seconds: their joint angles, pelvis height and offset and their root commands are
blended with C¹ weights, so poses and root velocities stay smooth. The root path is integrated
from the blended speeds and turning rate; footsteps are planned on it
(:mod:`~meva.motion.synthetic.steps`) so planted feet do not skate; the legs follow the feet by
inverse kinematics; the pelvis is lowered where the legs cannot reach, and a final
forward-kinematics pass puts the lowest planted sole point on y = 0.

Output (:func:`synthesize`): an :class:`AnnotatedClip` whose clip is a
:class:`~meva.motion.clip.MotionClip` in the canonical frame (+Y up, ground y = 0), source
``"synthetic"``, with the subject's betas.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import torch
from scipy.ndimage import gaussian_filter1d, maximum_filter1d

from meva.geometry.rotations import quat_slerp, quat_to_rotmat, rotmat_to_aa, rotmat_to_quat
from meva.motion.clip import MotionClip
from meva.motion.synthetic.action import Action, ActionPose, Commands, SegmentContext, ramp
from meva.motion.synthetic.anatomy import (
    ANKLE,
    HIP,
    KNEE,
    TOE,
    PoseChannels,
    ankle_rotation,
    rot_y,
)
from meva.motion.synthetic.locomotion import STANCE_REACH
from meva.motion.synthetic.rig import BodyRig, reach_height, solve_leg
from meva.motion.synthetic.steps import FootTargets, RootPath, StepPlanner, foot_trajectories
from meva.motion.synthetic.style import SubjectStyle

REACH_WINDOW_SECONDS = 0.2  # a lowering of the pelvis for reach is spread over ± this
MAX_ACCELERATION = 2.5  # m/s², for starting and stopping
PREROLL_SECONDS = 1.5  # a continuous first action runs this long before the first frame


@dataclass(frozen=True)
class AnnotatedClip:
    """A generated clip with what the generator knows about it.

    ``segments``: (action name, start s, end s) in order; ``contact`` (T, 2) whether the left
    and right foot is planted; ``joints`` (T, 24, 3) world joint positions (the body model's
    joints for the subject's betas and the clip's poses and translation).
    """

    clip: MotionClip
    segments: tuple[tuple[str, float, float], ...]
    contact: np.ndarray
    joints: np.ndarray


def _blend_weights(intervals: Sequence[tuple[float, float]], times: np.ndarray) -> np.ndarray:
    """(K, n) C¹ cross-fade weights summing to 1; segment k hands over to k + 1 during
    ``intervals[k]`` (K − 1 ordered, non-overlapping (from, to) intervals)."""
    K = len(intervals) + 1
    w = np.ones((K, times.shape[0]))
    for k, (a, b) in enumerate(intervals):
        fade = ramp(times, a, b)
        w[k] *= 1.0 - fade
        w[k + 1] *= fade
    return w


def _cumulative(rate: np.ndarray, dt: float) -> np.ndarray:
    """Trapezoidal running integral of ``rate`` (n, ...) from 0, sampled every ``dt``."""
    out = np.zeros_like(rate)
    out[1:] = np.cumsum(0.5 * (rate[1:] + rate[:-1]) * dt, axis=0)
    return out


def _slerp_rotmats(r0: np.ndarray, r1: np.ndarray, weight: np.ndarray) -> np.ndarray:
    """Per-frame slerp between rotation matrices (m, 3, 3) with ``weight`` (m,) in [0, 1]."""
    q0 = rotmat_to_quat(torch.from_numpy(r0))
    q1 = rotmat_to_quat(torch.from_numpy(r1))
    out = quat_to_rotmat(quat_slerp(q0, q1, torch.from_numpy(weight)))
    return out.numpy()


class _Composer:
    """Builds one clip from a schedule of (action, duration) for one subject."""

    def __init__(
        self,
        schedule: Sequence[tuple[Action, float]],
        style: SubjectStyle,
        rig: BodyRig,
        fps: float,
        transition: float,
    ) -> None:
        durations = np.array([d for _, d in schedule], dtype=np.float64)
        if np.any(durations < transition + 1.0 / fps):
            raise ValueError(
                f"durations: every segment must last longer than transition_seconds "
                f"({transition} s), got {durations.round(3).tolist()}"
            )
        self.actions = [a for a, _ in schedule]
        self.ends = np.cumsum(durations)
        self.starts = self.ends - durations
        n = round(self.ends[-1] * fps)
        self.times = np.arange(n) / fps
        self.dt = 1.0 / fps
        self.style, self.rig, self.transition = style, rig, transition
        half = 0.5 * transition
        self.weights = _blend_weights([(e - half, e + half) for e in self.ends[:-1]], self.times)
        self.frames = [np.flatnonzero(w > 0) for w in self.weights]

    def context(
        self, k: int, phase: np.ndarray, duty: np.ndarray, frames: np.ndarray | None = None
    ) -> SegmentContext:
        f = self.frames[k] if frames is None else frames
        return SegmentContext(
            start=float(self.starts[k]),
            end=float(self.ends[k]),
            times=self.times[f],
            phase=phase[f],
            clip_times=self.times,
            clip_phase=phase,
            clip_duty=duty,
            transition=self.transition,
            style=self.style,
            rig=self.rig,
        )

    def _command_intervals(self, commands: list[Commands]) -> list[tuple[float, float]]:
        """Hand-over intervals of the root commands.

        Speed changes take at least ``|Δv| / MAX_ACCELERATION``. A moving segment (walk, run,
        side-step) speeds up after its start and slows down before its end, inside itself,
        so its own footsteps carry the body; between two standing actions the commands
        cross-fade like the poses.
        """
        speeds = []
        for k, cmd in enumerate(commands):
            inside = (self.times >= self.starts[k]) & (self.times <= self.ends[k])
            speeds.append(np.array([cmd.lateral[inside].mean(), cmd.forward[inside].mean()]))
        durations = self.ends - self.starts
        intervals = []
        for k, e in enumerate(self.ends[:-1]):
            a, b = self.actions[k].moves, self.actions[k + 1].moves
            span = max(
                self.transition, float(np.linalg.norm(speeds[k] - speeds[k + 1])) / MAX_ACCELERATION
            )
            if a and b:
                span = min(span, 0.45 * min(durations[k], durations[k + 1]))
                intervals.append((e - 0.5 * span, e + 0.5 * span))
            elif a:
                span = min(span, 0.45 * durations[k])
                intervals.append((e - span, e))
            elif b:
                span = min(span, 0.45 * durations[k + 1])
                intervals.append((e, e + span))
            else:
                intervals.append((e - 0.5 * self.transition, e + 0.5 * self.transition))
        return intervals

    def root_path(self, heading0: float, phase0: float) -> tuple[RootPath, np.ndarray, np.ndarray]:
        """Integrate the blended commands: the root path, the gait phase (n,) and duty (n,)."""
        n = self.times.shape[0]
        everywhere, blank = np.arange(n), np.zeros(n)
        commands = [
            a.commands(self.context(k, blank, blank, everywhere))
            for k, a in enumerate(self.actions)
        ]
        weights = _blend_weights(self._command_intervals(commands), self.times)
        fwd, lat, yaw, cad, duty = (np.zeros(n) for _ in range(5))
        for w, cmd in zip(weights, commands, strict=True):
            fwd += w * cmd.forward
            lat += w * cmd.lateral
            yaw += w * cmd.yaw_rate
            cad += w * cmd.cadence
            duty += w * cmd.duty
        # A stance cannot carry the body further than the legs reach: faster means shorter.
        reach = STANCE_REACH * self.rig.stand_height * cad
        duty = np.minimum(duty, reach / np.maximum(np.hypot(fwd, lat), 1e-6))
        heading = heading0 + _cumulative(yaw, self.dt)
        phase = phase0 + _cumulative(cad, self.dt)
        velocity = np.stack(
            [
                np.sin(heading) * fwd + np.cos(heading) * lat,
                np.cos(heading) * fwd - np.sin(heading) * lat,
            ],
            axis=1,
        )
        xz = _cumulative(velocity, self.dt)
        return RootPath(self.times, xz[:, 0], xz[:, 1], heading), phase, duty

    def blended_pose(self, phase: np.ndarray, duty: np.ndarray) -> ActionPose:
        """Blend every segment's pose with the cross-fade weights."""
        n = self.times.shape[0]
        channels = PoseChannels.zeros(n)
        height, offset = np.zeros(n), np.zeros((n, 2))
        leg_weight = np.zeros((n, 2))
        legs = np.broadcast_to(np.eye(3), (n, 2, 4, 3, 3)).copy()
        best = np.zeros((n, 2))
        for k, action in enumerate(self.actions):
            pose = action.pose(self.context(k, phase, duty))
            f, w = self.frames[k], self.weights[k, self.frames[k]]
            pose.channels.blend_into(channels, w, f)
            height[f] += w * pose.pelvis_height
            offset[f] += w[:, None] * pose.offset
            lw = w[:, None] * pose.leg_weight
            leg_weight[f] += lw
            for side in (0, 1):
                take = lw[:, side] > best[f, side]
                legs[f[take], side] = pose.leg_rotations[take, side]
                best[f[take], side] = lw[take, side]
        return ActionPose(channels, height, offset, leg_weight, legs)

    def compose(
        self, heading0: float, phase0: float
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Local rotations (n, 24, 3, 3), pelvis positions (n, 3), foot contact (n, 2) and
        the root path's heading (n,)."""
        path, phase, duty = self.root_path(heading0, phase0)
        planner = StepPlanner(self.rig, path, self.style.toe_out)
        for k, action in enumerate(self.actions):
            action.plan_steps(self.context(k, phase, duty), planner)
        pose = self.blended_pose(phase, duty)
        pelvis_rel, local = pose.channels.to_rotations()
        root_rot = rot_y(path.heading) @ pelvis_rel
        c, s = np.cos(path.heading), np.sin(path.heading)
        pelvis_xz = np.stack(
            [
                path.x + c * pose.offset[:, 0] + s * pose.offset[:, 1],
                path.z - s * pose.offset[:, 0] + c * pose.offset[:, 1],
            ],
            axis=1,
        )
        feet = foot_trajectories(self.rig, planner, self.times, pose.pelvis_height)
        height = self._reachable_height(pose.pelvis_height, root_rot, pelvis_xz, feet)
        pelvis = np.stack([pelvis_xz[:, 0], height, pelvis_xz[:, 1]], axis=1)
        local[:, 0] = root_rot
        for side in (0, 1):
            hip, knee, ankle = solve_leg(
                self.rig, side, root_rot, pelvis, feet.ankle[:, side], feet.rotation[:, side]
            )
            toe = ankle_rotation(feet.toe_flex[:, side])
            w = pose.leg_weight[:, side]
            ik = (hip, knee, ankle, toe)
            for slot, joint in enumerate((HIP[side], KNEE[side], ANKLE[side], TOE[side])):
                rot = ik[slot].copy()
                f = np.flatnonzero(w > 1e-6)
                if f.size:
                    rot[f] = _slerp_rotmats(ik[slot][f], pose.leg_rotations[f, side, slot], w[f])
                local[:, joint] = rot
        return local, pelvis, feet.contact, path.heading

    def _reachable_height(
        self, wanted: np.ndarray, root_rot: np.ndarray, pelvis_xz: np.ndarray, feet: FootTargets
    ) -> np.ndarray:
        """The wanted pelvis height (n,), lowered wherever a leg could not reach its foot
        target (planted or swinging; a jump's flight follows the pelvis instead).

        The lowering is widened by ±``REACH_WINDOW_SECONDS`` and smoothed within it, so it
        is at least what every frame needs and never appears or vanishes in one frame.
        """
        limit = np.full_like(wanted, np.inf)
        for side in (0, 1):
            reach = reach_height(self.rig, side, root_rot, pelvis_xz, feet.ankle[:, side])
            limit = np.minimum(limit, np.where(feet.airborne[:, side], np.inf, reach))
        deficit = np.maximum(wanted - limit, 0.0)
        radius = max(1, round(REACH_WINDOW_SECONDS / self.dt))
        widened = maximum_filter1d(deficit, size=2 * radius + 1, mode="nearest")
        smooth = gaussian_filter1d(widened, sigma=radius / 3.0, mode="nearest", truncate=3.0)
        return wanted - smooth

    def ground(self, local: np.ndarray, pelvis: np.ndarray, contact: np.ndarray) -> np.ndarray:
        """Vertical shift (n,) putting the lowest planted sole point on y = 0.

        Frames with no foot planted (flight) take the shift interpolated from their neighbours.
        """
        glob, pos = self.rig.forward_kinematics(local, pelvis)
        soles = self.rig.sole_points(glob, pos)[..., 1]  # (n, 2, 3) heights
        planted = np.where(contact[:, :, None], soles, np.inf).reshape(len(soles), -1).min(axis=1)
        on = np.isfinite(planted)
        if not on.any():
            return np.zeros(len(soles))
        return np.interp(self.times, self.times[on], -planted[on])


def _segments_of(composer: _Composer, shift: float) -> tuple[tuple[str, float, float], ...]:
    return tuple(
        (a.name, max(0.0, float(s) - shift), float(e) - shift)
        for a, s, e in zip(composer.actions, composer.starts, composer.ends, strict=True)
    )


def _place(root: np.ndarray, pelvis: np.ndarray, turn: float) -> tuple[np.ndarray, np.ndarray]:
    """Turn the whole motion by ``turn`` about +Y and move frame 0's pelvis over the origin."""
    R = rot_y(np.array(turn))
    xz = pelvis - np.array([pelvis[0, 0], 0.0, pelvis[0, 2]])
    return R @ root, xz @ R.T


def synthesize(
    schedule: Sequence[tuple[Action, float]],
    style: SubjectStyle,
    rig: BodyRig,
    *,
    fps: float,
    transition: float,
    heading0: float,
    phase0: float,
    name: str,
    num_frames: int | None = None,
) -> AnnotatedClip:
    """Compose, ground and crop one clip; it starts facing ``heading0`` above the origin."""
    short = [round(d, 3) for _, d in schedule if d <= transition + 1.0 / fps]
    if short:
        raise ValueError(
            f"durations: every segment must last longer than transition_seconds "
            f"({transition} s), got {short}"
        )
    preroll = PREROLL_SECONDS if schedule[0][0].continuous else 0.0
    schedule = [(schedule[0][0], schedule[0][1] + preroll), *schedule[1:]]
    composer = _Composer(schedule, style, rig, fps, transition)
    local, pelvis, contact, heading = composer.compose(0.0, phase0)
    pelvis[:, 1] += composer.ground(local, pelvis, contact)
    first = round(preroll * fps)
    last = local.shape[0] if num_frames is None else first + num_frames
    local, pelvis, contact = local[first:last], pelvis[first:last], contact[first:last]
    local[:, 0], pelvis = _place(local[:, 0], pelvis, heading0 - heading[first])
    _, joints = rig.forward_kinematics(local, pelvis)
    poses = rotmat_to_aa(torch.from_numpy(local)).numpy()
    clip = MotionClip(
        poses=poses,
        trans=pelvis - rig.joints[0],
        fps=fps,
        source="synthetic",
        subject=style.subject,
        name=name,
        betas=style.betas,
    )
    return AnnotatedClip(
        clip=clip, segments=_segments_of(composer, preroll), contact=contact, joints=joints
    )
