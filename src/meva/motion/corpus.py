"""Motion corpora by config: ``load_corpus(cfg.motion, split, cache_dir)`` → list of clips.

``motion.name`` picks the source:

- ``synthetic``: the procedural generator (:func:`meva.motion.synthetic.synthetic_corpus`),
  called with the split and the other keys of ``conf/motion/synthetic.yaml``;
- ``bvh``: every file matching ``pattern`` under ``root``, retargeted to SMPL-24
  (:func:`meva.motion.retarget.load_bvh`), cached under ``cache_dir/bvh``;
- ``amass``: every motion ``.npz`` under ``root`` (:func:`meva.motion.amass.load_amass`).

Real corpora are split train/val/test by subject (a performer never appears in two splits), by
the rule in ``motion.split`` (:class:`SubjectSplit`): explicit subject lists, or a deterministic
hash of the subject id.
"""

from __future__ import annotations

import hashlib
import logging
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

from tqdm import tqdm

from meva.motion.amass import SHAPE_FILE_NAME, load_amass
from meva.motion.clip import MotionClip
from meva.motion.retarget import builtin_target, cmu_subject, load_bvh

log = logging.getLogger(__name__)

__all__ = ["SPLITS", "SubjectSplit", "load_corpus"]

SPLITS = ("train", "val", "test")


def _subject_list(value: Sequence[object] | None) -> tuple[str, ...] | None:
    if value is None:
        return None
    return tuple(str(int(v)) if str(v).isdigit() else str(v) for v in value)


@dataclass(frozen=True)
class SubjectSplit:
    """The train/val/test rule of a real corpus (``motion.split``).

    ``by="subjects"``: ``val`` and ``test`` list subjects; ``train`` lists them too, or is None
    for "every other subject". ``by="hash"``: a subject goes to test when the hash of
    ``salt:subject`` (SHA-256, read as a number in [0, 1)) is below ``test_fraction``, to val
    when below ``test_fraction + val_fraction``, else to train. Numeric ids compare without
    leading zeros (CMU ``02`` is ``2``).
    """

    by: Literal["subjects", "hash"] = "hash"
    train: Sequence[object] | None = None
    val: Sequence[object] | None = None
    test: Sequence[object] | None = None
    val_fraction: float = 0.15
    test_fraction: float = 0.15
    salt: str = "meva"

    def __post_init__(self) -> None:
        if self.by not in ("subjects", "hash"):
            raise ValueError(f"motion.split.by: expected 'subjects' or 'hash', got {self.by!r}")
        for name in SPLITS:
            object.__setattr__(self, name, _subject_list(getattr(self, name)))
        if self.by == "subjects":
            lists = {n: set(getattr(self, n) or ()) for n in SPLITS}
            overlap = (lists["train"] & lists["val"]) | (lists["train"] & lists["test"])
            overlap |= lists["val"] & lists["test"]
            if overlap:
                raise ValueError(f"motion.split: subjects {sorted(overlap)} are in two splits")
        fractions = (self.val_fraction, self.test_fraction)
        if min(fractions) < 0 or sum(fractions) >= 1:
            raise ValueError(
                f"motion.split: val_fraction and test_fraction must be >= 0 and sum "
                f"below 1, got {fractions}"
            )

    def assign(self, subject: str) -> str | None:
        """The split of ``subject`` (None: in no list of an explicit split)."""
        subject = _subject_list([subject])[0]  # type: ignore[index]
        if self.by == "hash":
            digest = hashlib.sha256(f"{self.salt}:{subject}".encode()).digest()
            u = int.from_bytes(digest[:8], "big") / 2.0**64
            if u < self.test_fraction:
                return "test"
            return "val" if u < self.test_fraction + self.val_fraction else "train"
        for name in ("val", "test"):
            if subject in (getattr(self, name) or ()):
                return name
        if self.train is None or subject in self.train:
            return "train"
        return None


def _split_of(cfg: Mapping) -> SubjectSplit:
    split = cfg.get("split")
    if split is None:
        return SubjectSplit()
    return SubjectSplit(**dict(split))


def _select(
    files: Sequence[Path], subjects: Sequence[str], rule: SubjectSplit, split: str, where: str
) -> list[tuple[Path, str]]:
    chosen = [(f, s) for f, s in zip(files, subjects, strict=True) if rule.assign(s) == split]
    if not chosen:
        raise ValueError(
            f"{where}: no clip falls in split {split!r} under motion.split={rule} "
            f"(subjects found: {sorted(set(subjects))})"
        )
    return chosen


def _files(root: Path, pattern: str, kind: str) -> list[Path]:
    if not root.is_dir():
        raise FileNotFoundError(f"motion.root: {kind} folder not found: {root}")
    files = sorted(p for p in root.glob(pattern) if p.is_file())
    if not files:
        raise FileNotFoundError(f"motion.root: no files matching {pattern!r} under {root}")
    return files


def _load_bvh_corpus(cfg: Mapping, split: str, cache_dir: Path | None) -> list[MotionClip]:
    root = Path(str(cfg["root"]))
    files = _files(root, str(cfg.get("pattern", "**/*.bvh")), "BVH")
    subjects = [cmu_subject(f.stem) for f in files]
    chosen = _select(files, subjects, _split_of(cfg), split, str(root))
    target = builtin_target()
    return [
        load_bvh(
            f,
            mapping_file=cfg.get("mapping_file"),
            convention=cfg.get("convention"),
            cache_dir=None if cache_dir is None else cache_dir / "bvh",
            target=target,
            target_fps=cfg.get("fps", 30.0),
            subject=subject,
            skip_frames=cfg.get("skip_frames"),
        )
        for f, subject in tqdm(chosen, desc=f"BVH {split}", unit="file", disable=len(chosen) < 50)
    ]


def _load_amass_corpus(cfg: Mapping, split: str) -> list[MotionClip]:
    root = Path(str(cfg["root"]))
    files = [
        f
        for f in _files(root, str(cfg.get("pattern", "**/*.npz")), "AMASS")
        if f.name != SHAPE_FILE_NAME
    ]
    subjects = [f.parent.relative_to(root).as_posix() for f in files]
    subjects = [root.name if s == "." else s for s in subjects]
    chosen = _select(files, subjects, _split_of(cfg), split, str(root))
    return [
        load_amass(
            f, target_fps=cfg.get("fps", 30.0), z_up=bool(cfg.get("z_up", True)), subject=subject
        )
        for f, subject in tqdm(chosen, desc=f"AMASS {split}", unit="file", disable=len(chosen) < 50)
    ]


def load_corpus(
    motion_cfg: Mapping, split: str, cache_dir: str | os.PathLike | None = None
) -> list[MotionClip]:
    """The clips of ``split`` ("train", "val" or "test") of the corpus ``motion_cfg`` describes."""
    if split not in SPLITS:
        raise ValueError(f"split: expected one of {SPLITS}, got {split!r}")
    name = motion_cfg.get("name")
    cache = None if cache_dir is None else Path(cache_dir)
    if name == "bvh":
        clips = _load_bvh_corpus(motion_cfg, split, cache)
    elif name == "amass":
        clips = _load_amass_corpus(motion_cfg, split)
    elif name == "synthetic":
        from meva.motion.synthetic import synthetic_corpus

        options = {k: v for k, v in dict(motion_cfg).items() if k != "name"}
        clips = synthetic_corpus(split, **options)
    else:
        raise ValueError(f"motion.name: expected 'synthetic', 'bvh' or 'amass', got {name!r}")
    frames = sum(c.num_frames for c in clips)
    log.info(
        "Motion corpus <motion=%s> split %s: %d clips, %d frames", name, split, len(clips), frames
    )
    return clips
