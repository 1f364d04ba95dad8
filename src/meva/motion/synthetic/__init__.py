"""The procedural motion generator: the default motion corpus (``motion=synthetic``).

It offers a corpus split by subject (:func:`synthetic_corpus`), one clip of chosen actions
(:func:`generate_clip`, or :func:`generate_annotated_clip` with segments, foot contact and world
joints), the twelve action families (:data:`ACTION_FAMILIES`) and a split's subjects
(:func:`subject_styles`). Clips are :class:`~meva.motion.clip.MotionClip` at 30 fps, +Y up,
ground at y = 0; the same seed gives identical arrays. ``docs/synthetic.md`` tells how a clip
is made.

The modules, in the order a clip is made:

- ``style``: a subject's body shape and movement style (:class:`SubjectStyle`);
- ``rig``: the subject's skeleton, foot soles, forward and inverse kinematics;
- ``anatomy``: anatomical joint angles → SMPL local rotations;
- ``action``: the interface of an action family and what the families share;
- ``locomotion``, ``gestures``, ``whole_body``: the families (stepping, arm gestures, whole-body
  events);
- ``steps``: footstep planning and foot trajectories;
- ``compose``: blending the segments of a schedule into one grounded clip;
- ``generate``: the entry points above.
"""

from meva.motion.synthetic.compose import AnnotatedClip
from meva.motion.synthetic.generate import (
    ACTION_FAMILIES,
    DEFAULT_SUBJECTS,
    generate_annotated_clip,
    generate_clip,
    subject_styles,
    synthetic_corpus,
)
from meva.motion.synthetic.style import SubjectStyle, sample_subject

__all__ = [
    "ACTION_FAMILIES",
    "DEFAULT_SUBJECTS",
    "AnnotatedClip",
    "SubjectStyle",
    "generate_annotated_clip",
    "generate_clip",
    "sample_subject",
    "subject_styles",
    "synthetic_corpus",
]
