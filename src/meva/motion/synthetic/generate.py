"""The generator's entry points: the action families, one clip, a split's subjects, a corpus.

A corpus split has its own subjects (:func:`subject_styles`, seeded by (seed, split)); each
subject's clips string together segments whose families come from a shuffled cycle, so every
family appears equally often per subject and never twice in a row. A clip's segments are
composed into motion by :mod:`~meva.motion.synthetic.compose`. Everything is drawn from numpy
generators seeded by (seed, split, subject, clip): the same seed gives identical arrays.
"""

from __future__ import annotations

import logging
import zlib
from collections.abc import Iterator, Sequence
from typing import Any

import numpy as np
from tqdm import tqdm

from meva.geometry.body import BodyModel
from meva.motion.clip import CANONICAL_FPS, MotionClip
from meva.motion.synthetic.action import Action, DrawContext
from meva.motion.synthetic.compose import AnnotatedClip, synthesize
from meva.motion.synthetic.gestures import ArmCircles, Idle, Reach, Wave
from meva.motion.synthetic.locomotion import Run, SideStep, Turn, Walk
from meva.motion.synthetic.rig import BodyRig
from meva.motion.synthetic.style import SubjectStyle, sample_subject
from meva.motion.synthetic.whole_body import Jump, Kick, SitStand, Squat

log = logging.getLogger(__name__)

ACTION_FAMILIES: dict[str, type[Action]] = {
    cls.name: cls
    for cls in (
        Walk,
        Run,
        Jump,
        Turn,
        Wave,
        Squat,
        Kick,
        SitStand,
        Reach,
        SideStep,
        ArmCircles,
        Idle,
    )
}
DEFAULT_SUBJECTS = {"train": 24, "val": 4, "test": 4}


def _check_actions(actions: Sequence[str]) -> list[str]:
    names = [actions] if isinstance(actions, str) else list(actions)
    if not names:
        raise ValueError("actions: expected at least one action family")
    unknown = [a for a in names if a not in ACTION_FAMILIES]
    if unknown:
        raise ValueError(f"actions: unknown families {unknown}; known: {sorted(ACTION_FAMILIES)}")
    return names


def _draw_schedule(
    names: Sequence[str],
    durations: Sequence[float] | None,
    rng: np.random.Generator,
    style: SubjectStyle,
    transition: float,
) -> list[tuple[Action, float]]:
    if durations is not None and len(durations) != len(names):
        raise ValueError(f"durations: expected one per action ({len(names)}), got {len(durations)}")
    schedule = []
    for i, name in enumerate(names):
        want = None if durations is None else float(durations[i])
        schedule.append(ACTION_FAMILIES[name].draw(DrawContext(rng, style, want, transition)))
    return schedule


def generate_annotated_clip(
    actions: Sequence[str],
    durations: Sequence[float] | None = None,
    *,
    seed: int = 0,
    style: SubjectStyle | None = None,
    body: BodyModel | None = None,
    initial_heading: float = 0.0,
    transition_seconds: float = 0.5,
    fps: float = CANONICAL_FPS,
    name: str | None = None,
) -> AnnotatedClip:
    """Generate one clip performing ``actions`` in order, with the generator's annotations.

    ``durations`` (seconds, one per action) default to each action's natural length (drawn);
    ``style`` defaults to a subject drawn from ``seed``; ``body`` is the body model whose
    skeleton and soles the motion is fitted to (default: :meth:`BodyModel.builtin`);
    ``initial_heading`` (rad) is the facing direction at frame 0 (0 faces +Z). Raises
    ValueError for an unknown action or a duration too short for it.
    """
    names = _check_actions(actions)
    if not fps > 0:
        raise ValueError(f"fps: expected a positive frame rate, got {fps}")
    if transition_seconds < 0:
        raise ValueError(f"transition_seconds: expected ≥ 0, got {transition_seconds}")
    rng = np.random.default_rng(np.random.SeedSequence([int(seed), 0x5EED]))
    style = style or sample_subject(rng, f"syn-clip-{seed}")
    rig = BodyRig.from_body(body or BodyModel.builtin(), style.betas)
    schedule = _draw_schedule(names, durations, rng, style, transition_seconds)
    return synthesize(
        schedule,
        style,
        rig,
        fps=fps,
        transition=transition_seconds,
        heading0=initial_heading,
        phase0=float(rng.uniform()),
        name=name or "-".join(names),
    )


def generate_clip(
    actions: Sequence[str], durations: Sequence[float] | None = None, **options: Any
) -> MotionClip:
    """Generate one clip performing ``actions`` in order: the clip of
    :func:`generate_annotated_clip`, whose keywords ``options`` takes (``seed``, ``style``,
    ``body``, ``initial_heading``, ``transition_seconds``, ``fps``, ``name``; a misspelt one
    raises TypeError there)."""
    return generate_annotated_clip(actions, durations, **options).clip


def _split_code(split: str) -> int:
    """A stable integer for a split name (so each split seeds its own subjects)."""
    return zlib.crc32(split.encode("utf-8"))


def subject_styles(split: str, seed: int, count: int) -> list[SubjectStyle]:
    """The ``count`` subjects of ``split`` for ``seed`` (ids ``syn{seed}-{split}-{i:03d}``)."""
    return [
        sample_subject(
            np.random.default_rng(np.random.SeedSequence([seed, _split_code(split), i])),
            f"syn{seed}-{split}-{i:03d}",
        )
        for i in range(count)
    ]


def _corpus_schedule(
    rng: np.random.Generator,
    names: Sequence[str],
    order: list[str],
    style: SubjectStyle,
    seconds: float,
    transition: float,
) -> list[tuple[Action, float]]:
    """Segments until ``seconds`` are covered, families taken from the subject's running
    ``order`` (a shuffled cycle, so every family appears equally often per subject)."""
    schedule, total = [], 0.0
    while total < seconds:
        if not order:
            order.extend(rng.permutation(list(names)).tolist())
        name = order.pop(0)
        if schedule and schedule[-1][0].name == name and len(names) > 1:
            order.append(name)
            continue
        action, duration = ACTION_FAMILIES[name].draw(DrawContext(rng, style, None, transition))
        schedule.append((action, duration))
        total += duration
    return schedule


def _check_corpus_sizes(clips_per_subject: int, seconds: float, transition: float) -> None:
    if clips_per_subject < 1:
        raise ValueError(f"clips_per_subject: expected ≥ 1, got {clips_per_subject}")
    if not seconds > transition:
        raise ValueError(f"seconds: expected > transition_seconds, got {seconds}")


def _clip_stream(seed: int, split: str, index: int) -> np.random.Generator:
    """The random stream of subject ``index``'s clips, apart from the one that drew its style."""
    return np.random.default_rng(np.random.SeedSequence([seed, _split_code(split), index, 1]))


def _subject_clips(
    style: SubjectStyle,
    rig: BodyRig,
    rng: np.random.Generator,
    names: Sequence[str],
    count: int,
    seconds: float,
    transition: float,
) -> Iterator[MotionClip]:
    """One subject's ``count`` corpus clips of ``seconds``, drawn from its stream ``rng``, the
    families taken in turn from one shuffled cycle over all its clips."""
    order: list[str] = []
    for c in range(count):
        schedule = _corpus_schedule(rng, names, order, style, seconds, transition)
        annotated = synthesize(
            schedule,
            style,
            rig,
            fps=CANONICAL_FPS,
            transition=transition,
            heading0=float(rng.uniform(0, 2 * np.pi)),
            phase0=float(rng.uniform()),
            name=f"{style.subject}-c{c:02d}",
            num_frames=round(seconds * CANONICAL_FPS),
        )
        yield annotated.clip


def synthetic_corpus(
    split: str,
    seed: int = 0,
    subjects_per_split: dict[str, int] | None = None,
    clips_per_subject: int = 4,
    seconds: float = 10.0,
    actions: Sequence[str] | None = None,
    transition_seconds: float = 0.5,
    body: BodyModel | None = None,
) -> list[MotionClip]:
    """The synthetic corpus of one split: ``clips_per_subject`` clips of ``seconds`` per subject.

    ``subjects_per_split`` maps split names to subject counts (default
    :data:`DEFAULT_SUBJECTS`: 24 train, 4 val, 4 test); subjects are seeded by (``seed``,
    ``split``), so splits never share a subject. ``actions`` restricts the families (default:
    all of :data:`ACTION_FAMILIES`). Clips start facing a random heading at the origin.
    """
    counts = dict(DEFAULT_SUBJECTS if subjects_per_split is None else subjects_per_split)
    if split not in counts:
        raise ValueError(f"split: expected one of {sorted(counts)}, got {split!r}")
    _check_corpus_sizes(clips_per_subject, seconds, transition_seconds)
    names = _check_actions(list(ACTION_FAMILIES) if actions is None else actions)
    body = body or BodyModel.builtin()
    clips = []
    styles = subject_styles(split, seed, counts[split])
    with tqdm(
        total=len(styles) * clips_per_subject, desc=f"synthetic {split}", disable=None, leave=False
    ) as bar:
        for index, style in enumerate(styles):
            rig = BodyRig.from_body(body, style.betas)
            rng = _clip_stream(seed, split, index)
            for clip in _subject_clips(
                style, rig, rng, names, clips_per_subject, seconds, transition_seconds
            ):
                clips.append(clip)
                bar.update()
    log.info(
        "Synthetic corpus <motion.split=%s>: %d clips of %.1f s from %d subjects",
        split,
        len(clips),
        seconds,
        len(styles),
    )
    return clips
