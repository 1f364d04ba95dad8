"""Per-subject movement style for the motion generator: body shape, speed, posture, handedness.

A subject is one draw of :class:`SubjectStyle`; every clip of that subject moves with it, so
subjects differ the way performers in a mocap corpus do. Ranges (uniform unless noted) follow
typical adult values: walking at 102–120 steps/min with a stride (two steps) of 1.4–1.7 standing
pelvis heights (about 1.2–1.6 m, 1.0–1.5 m/s), running at 162–180 steps/min with strides of
2.3–2.9 pelvis heights (2.5–3.8 m/s), arm swing 12–32°, 85 % right-handed.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

NUM_BETAS = 10
BETA_LIMIT = 2.0


@dataclass(frozen=True)
class SubjectStyle:
    """How one synthetic subject moves. Angles in radians, lengths in metres, times in seconds.

    ``dominant`` is the side (0 left, 1 right) that waves, reaches and kicks; ``walk_cadence``
    and ``run_cadence`` are gait cycles (two steps) per second and ``walk_stride``/``run_stride``
    the distance covered per cycle in standing pelvis heights; ``amplitude`` scales gesture
    sizes and ``tempo`` their speed (1 = nominal); ``squat_depth`` is the pelvis drop of a squat
    as a fraction of standing pelvis height.
    """

    subject: str
    betas: np.ndarray
    dominant: int
    walk_stride: float
    walk_cadence: float
    run_stride: float
    run_cadence: float
    arm_swing: float
    elbow_bend: float
    arm_abduction: float
    trunk_lean: float
    head_pitch: float
    shoulder_slump: float
    stance_width: float
    toe_out: float
    step_height: float
    amplitude: float
    tempo: float
    jump_height: float
    squat_depth: float
    pelvis_sway: float
    pelvis_turn: float

    def __post_init__(self) -> None:
        betas = np.asarray(self.betas, dtype=np.float64)
        if betas.shape != (NUM_BETAS,):
            raise ValueError(
                f"subject {self.subject}: betas must have shape (10,), got {betas.shape}"
            )
        if self.dominant not in (0, 1):
            raise ValueError(
                f"subject {self.subject}: dominant must be 0 or 1, got {self.dominant}"
            )
        object.__setattr__(self, "betas", betas)


def sample_subject(rng: np.random.Generator, subject: str) -> SubjectStyle:
    """Draw one subject's style (and body shape, betas ~ N(0, 1) clipped to ±2) from ``rng``."""
    deg = np.radians
    u = rng.uniform
    return SubjectStyle(
        subject=subject,
        betas=np.clip(rng.normal(0.0, 1.0, NUM_BETAS), -BETA_LIMIT, BETA_LIMIT),
        dominant=int(rng.uniform() < 0.85),
        walk_stride=u(1.4, 1.7),
        walk_cadence=u(0.85, 1.0),
        run_stride=u(2.3, 2.9),
        run_cadence=u(1.35, 1.5),
        arm_swing=deg(u(12.0, 32.0)),
        elbow_bend=deg(u(8.0, 25.0)),
        arm_abduction=deg(u(5.0, 12.0)),
        trunk_lean=deg(u(-2.0, 8.0)),
        head_pitch=deg(u(-5.0, 8.0)),
        shoulder_slump=deg(u(-3.0, 6.0)),
        stance_width=u(0.9, 1.3),
        toe_out=deg(u(2.0, 12.0)),
        step_height=u(0.05, 0.09),
        amplitude=u(0.8, 1.2),
        tempo=u(0.85, 1.15),
        jump_height=u(0.12, 0.3),
        squat_depth=u(0.25, 0.42),
        pelvis_sway=u(0.015, 0.035),
        pelvis_turn=deg(u(3.0, 8.0)),
    )
