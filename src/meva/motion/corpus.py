"""Motion corpora by config: ``load_corpus(cfg.motion, split, cache_dir)`` → list of clips.

``motion.name`` picks the source:

- ``synthetic``: the procedural generator (:func:`meva.motion.synthetic.synthetic_corpus`),
  called with the split and the other keys of ``conf/motion/synthetic.yaml``;
- ``bvh``: every file matching ``pattern`` under ``root`` (a pattern ending in ``.bvh`` also
  matches the compressed ``.bvh.xz`` / ``.bvh.gz`` / ``.bvh.bz2``), retargeted to SMPL-24
  (:func:`meva.motion.retarget.load_bvh`), cached under ``cache_dir/bvh``, converted by
  ``workers`` processes (``conf/motion/bvh.yaml``, ``bandai.yaml``);
- ``amass``: every motion ``.npz`` under ``root`` (:func:`meva.motion.amass.load_amass`);
- ``mix``: several of the above (``corpora``: name → ``{corpus, share, splits}``), each giving
  the splits it lists; :func:`load_parts` keeps them apart with their training ``share`` (the
  fraction of training windows drawn from each, :func:`part_weights`), :func:`load_corpus`
  concatenates them (``conf/motion/mocap.yaml``).

Real corpora are split train/val/test by the rule in ``motion.split`` (:class:`SubjectSplit`):
by subject (a performer never appears in two splits: explicit lists, or a deterministic hash of
the subject id) or by clip name (``by: names``: glob patterns, for corpora without performer
ids such as Bandai-Namco's). An empty split is an error naming the split and the corpus.
"""

from __future__ import annotations

import fnmatch
import hashlib
import logging
import math
import os
from collections.abc import Mapping, Sequence
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from functools import partial
from multiprocessing import get_all_start_methods, get_context
from pathlib import Path
from typing import Literal

from tqdm import tqdm

from meva.motion.amass import SHAPE_FILE_NAME, load_amass
from meva.motion.bvh import BVH_SUFFIXES, bvh_stem
from meva.motion.clip import MotionClip
from meva.motion.retarget import RetargetTarget, builtin_target, cmu_subject, load_bvh
from meva.motion.synthetic import synthetic_corpus

log = logging.getLogger(__name__)

__all__ = [
    "SPLITS",
    "CorpusPart",
    "SubjectSplit",
    "corpus_files",
    "corpus_label",
    "describe_split",
    "load_corpus",
    "load_parts",
    "part_weights",
]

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
    leading zeros (CMU ``02`` is ``2``). ``by="names"``: ``val``, ``test`` (and ``train``, or
    None for "every other clip") are glob patterns (``fnmatch``, case-sensitive) matched against
    each clip's name, e.g. ``dataset-1_*_happy_*``; a name two lists match is an error.
    """

    by: Literal["subjects", "hash", "names"] = "hash"
    train: Sequence[object] | None = None
    val: Sequence[object] | None = None
    test: Sequence[object] | None = None
    val_fraction: float = 0.15
    test_fraction: float = 0.15
    salt: str = "meva"

    def __post_init__(self) -> None:
        if self.by not in ("subjects", "hash", "names"):
            raise ValueError(
                f"motion.split.by: expected 'subjects', 'hash' or 'names', got {self.by!r}"
            )
        for name in SPLITS:
            value = getattr(self, name)
            if self.by == "names":
                value = None if value is None else tuple(str(v) for v in value)
            else:
                value = _subject_list(value)
            object.__setattr__(self, name, value)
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
        """The split of ``subject`` (a clip name for ``by="names"``; None: in no list of an
        explicit split)."""
        if self.by == "names":
            return self._assign_name(subject)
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

    def _assign_name(self, name: str) -> str | None:
        hits = [s for s in SPLITS if _matches(name, getattr(self, s))]
        if len(hits) > 1:
            raise ValueError(
                f"motion.split: clip {name!r} matches the patterns of splits {hits}; a clip "
                "must fall in one split"
            )
        if hits:
            return hits[0]
        return "train" if self.train is None else None

    @property
    def unit(self) -> str:
        """What the rule splits: ``"subject"`` or ``"name"`` (each clip on its own)."""
        return "name" if self.by == "names" else "subject"


def _matches(name: str, patterns: Sequence[str] | None) -> bool:
    return any(fnmatch.fnmatchcase(name, p) for p in patterns or ())


def _split_of(cfg: Mapping) -> SubjectSplit:
    split = cfg.get("split")
    if split is None:
        return SubjectSplit()
    return SubjectSplit(**dict(split))


def _select(
    files: Sequence[Path],
    units: Sequence[str],
    rule: SubjectSplit,
    split: str,
    corpus: str,
    where: str,
) -> list[tuple[Path, str]]:
    """The (file, unit) pairs of ``split``; an empty split names the split and the corpus."""
    chosen = [(f, s) for f, s in zip(files, units, strict=True) if rule.assign(s) == split]
    if not chosen:
        found = sorted(set(units))
        shown = found if len(found) <= 30 else [*found[:30], f"… ({len(found)} in all)"]
        raise ValueError(
            f"motion={corpus} ({where}): split {split!r} is empty: no clip falls in it under "
            f"motion.split={rule} ({rule.unit}s found: {shown})"
        )
    return chosen


def _files(root: Path, pattern: str, kind: str) -> list[Path]:
    if not root.is_dir():
        raise FileNotFoundError(f"motion.root: {kind} folder not found: {root}")
    patterns = [pattern]
    if kind == "BVH" and pattern.lower().endswith(".bvh"):
        patterns += [pattern + suffix[len(".bvh") :] for suffix in BVH_SUFFIXES[1:]]
    files = sorted({p for pat in patterns for p in root.glob(pat) if p.is_file()})
    if not files:
        raise FileNotFoundError(f"motion.root: no files matching {patterns} under {root}")
    return files


def _bvh_units(files: Sequence[Path], rule: SubjectSplit) -> tuple[list[str], list[str]]:
    """(split units, subjects) of BVH files: the CMU subject, or the clip name for by=names."""
    names = [bvh_stem(f) for f in files]
    subjects = [cmu_subject(n) for n in names]
    return (names if rule.unit == "name" else subjects), subjects


def _load_bvh_corpus(
    cfg: Mapping, split: str, cache_dir: Path | None, corpus: str
) -> list[MotionClip]:
    root = Path(str(cfg["root"]))
    files = _files(root, str(cfg.get("pattern", "**/*.bvh")), "BVH")
    rule = _split_of(cfg)
    units, subjects = _bvh_units(files, rule)
    subject_of = dict(zip(files, subjects, strict=True))
    chosen = [f for f, _ in _select(files, units, rule, split, corpus, str(root))]
    convert = partial(
        _load_one_bvh,
        mapping_file=cfg.get("mapping_file"),
        convention=cfg.get("convention"),
        cache_dir=None if cache_dir is None else cache_dir / "bvh",
        target=builtin_target(),
        target_fps=cfg.get("fps", 30.0),
        skip_frames=cfg.get("skip_frames"),
    )
    jobs = [(f, subject_of[f]) for f in chosen]
    workers = min(int(cfg.get("workers") or 1), len(jobs))
    bar = partial(tqdm, desc=f"BVH {split}", unit="file", total=len(jobs), disable=len(jobs) < 50)
    if workers <= 1:
        return [convert(job) for job in bar(jobs)]
    # Each clip is parsed and retargeted in a worker process (numpy/scipy work, GIL-bound in
    # one process). Forked where the platform can (as torch's DataLoader workers are), so a
    # caller's script needs no `if __name__ == "__main__"` guard; the workers run no torch.
    context = get_context("fork" if "fork" in get_all_start_methods() else "spawn")
    with ProcessPoolExecutor(workers, mp_context=context) as pool:
        return list(bar(pool.map(convert, jobs, chunksize=max(1, len(jobs) // (8 * workers)))))


def _load_one_bvh(
    job: tuple[Path, str],
    mapping_file: str | None,
    convention: str | None,
    cache_dir: Path | None,
    target: RetargetTarget,
    target_fps: float | None,
    skip_frames: int | None,
) -> MotionClip:
    path, subject = job
    return load_bvh(path, mapping_file=mapping_file, convention=convention, cache_dir=cache_dir,
                    target=target, target_fps=target_fps, subject=subject,
                    skip_frames=skip_frames)  # fmt: skip


def _load_amass_corpus(cfg: Mapping, split: str) -> list[MotionClip]:
    root = Path(str(cfg["root"]))
    files = [
        f
        for f in _files(root, str(cfg.get("pattern", "**/*.npz")), "AMASS")
        if f.name != SHAPE_FILE_NAME
    ]
    subjects = [f.parent.relative_to(root).as_posix() for f in files]
    subjects = [root.name if s == "." else s for s in subjects]
    if _split_of(cfg).unit == "name":
        raise ValueError("motion.split.by: AMASS corpora split by subject folder ('subjects' or "
                         "'hash'), not by 'names'")  # fmt: skip
    chosen = _select(files, subjects, _split_of(cfg), split, "amass", str(root))
    return [
        load_amass(
            f, target_fps=cfg.get("fps", 30.0), z_up=bool(cfg.get("z_up", True)), subject=subject
        )
        for f, subject in tqdm(chosen, desc=f"AMASS {split}", unit="file", disable=len(chosen) < 50)
    ]


@dataclass(frozen=True)
class CorpusPart:
    """One corpus of a (possibly mixed) split: its ``name``, the ``share`` of training windows
    drawn from it, and its ``clips``."""

    name: str
    share: float
    clips: list[MotionClip]


def _mixture(motion_cfg: Mapping) -> dict[str, dict]:
    """The ``corpora`` of a ``mix`` config, checked: each has a corpus, a share in (0, 1] and
    the splits it gives; the shares sum to 1."""
    corpora = motion_cfg.get("corpora")
    if not isinstance(corpora, Mapping) or not corpora:
        raise ValueError("motion.corpora: a mix needs a mapping name → {corpus, share, splits}")
    out = {}
    for name, part in corpora.items():
        where = f"motion.corpora.{name}"
        if not isinstance(part, Mapping) or not isinstance(part.get("corpus"), Mapping):
            raise ValueError(f"{where}: expected {{corpus: <a motion config>, share, splits}}")
        unknown = sorted(set(part) - {"corpus", "share", "splits"})
        if unknown:
            raise ValueError(f"{where}: unknown keys {unknown} (expected corpus, share, splits)")
        share = float(part.get("share", 0.0))
        splits = tuple(part.get("splits") or ())
        if not 0.0 < share <= 1.0:
            raise ValueError(f"{where}.share: expected a fraction in (0, 1], got {share}")
        if not splits or not set(splits) <= set(SPLITS):
            raise ValueError(f"{where}.splits: expected a non-empty subset of {SPLITS}, got "
                             f"{list(splits)}")  # fmt: skip
        if part["corpus"].get("name") == "mix":
            raise ValueError(f"{where}.corpus: a mix cannot contain another mix")
        out[str(name)] = {"corpus": part["corpus"], "share": share, "splits": splits}
    total = sum(p["share"] for p in out.values() if "train" in p["splits"])
    if not math.isclose(total, 1.0, abs_tol=1e-6):
        raise ValueError(
            f"motion.corpora: the shares of the corpora that give 'train' must sum to 1, got "
            f"{total} ({ {n: p['share'] for n, p in out.items()} })"
        )
    return out


def load_parts(
    motion_cfg: Mapping, split: str, cache_dir: str | os.PathLike | None = None
) -> list[CorpusPart]:
    """The corpora of ``split``, kept apart: one part (share 1) for a plain corpus; for a
    ``mix``, every corpus that lists ``split`` in its ``splits``, with its share."""
    if split not in SPLITS:
        raise ValueError(f"split: expected one of {SPLITS}, got {split!r}")
    if motion_cfg.get("name") != "mix":
        return [CorpusPart(str(motion_cfg.get("name")), 1.0, load_corpus(motion_cfg, split,
                                                                          cache_dir))]  # fmt: skip
    parts = [
        CorpusPart(name, part["share"], load_corpus(part["corpus"], split, cache_dir, label=name))
        for name, part in _mixture(motion_cfg).items()
        if split in part["splits"]
    ]
    if not parts:
        raise ValueError(f"motion=mix: split {split!r} is empty: no corpus of motion.corpora "
                         "lists it in its splits")  # fmt: skip
    return parts


def part_weights(parts: Sequence[CorpusPart], windows: Sequence[float]) -> list[float] | None:
    """Per-clip sampling weights that draw each part's ``share`` of the training windows
    (``windows[k]``: part k's number of whole windows); None for a single part (uniform)."""
    if len(parts) == 1:
        return None
    out: list[float] = []
    for part, count in zip(parts, windows, strict=True):
        if count <= 0:
            raise ValueError(f"corpus {part.name!r}: no clip is as long as the window")
        out += [part.share / count] * len(part.clips)
    return out


def load_corpus(
    motion_cfg: Mapping,
    split: str,
    cache_dir: str | os.PathLike | None = None,
    label: str | None = None,
) -> list[MotionClip]:
    """The clips of ``split`` ("train", "val" or "test") of the corpus ``motion_cfg`` describes
    (a ``mix``: its parts' clips, concatenated). ``label`` names the corpus in logs and errors
    (default: ``motion.name``)."""
    if split not in SPLITS:
        raise ValueError(f"split: expected one of {SPLITS}, got {split!r}")
    name = motion_cfg.get("name")
    label = corpus_label(motion_cfg) if label is None else label
    cache = None if cache_dir is None else Path(cache_dir)
    if name == "mix":
        return [c for part in load_parts(motion_cfg, split, cache) for c in part.clips]
    if name == "bvh":
        clips = _load_bvh_corpus(motion_cfg, split, cache, label)
    elif name == "amass":
        clips = _load_amass_corpus(motion_cfg, split)
    elif name == "synthetic":
        options = {k: v for k, v in dict(motion_cfg).items() if k != "name"}
        clips = synthetic_corpus(split, **options)
    else:
        raise ValueError(
            f"motion.name: expected 'synthetic', 'bvh', 'amass' or 'mix', got {name!r}"
        )
    frames = sum(c.num_frames for c in clips)
    log.info(
        "Motion corpus <motion=%s> split %s: %d clips, %d frames", label, split, len(clips), frames
    )
    return clips


def corpus_label(motion_cfg: Mapping) -> str:
    """A short name of a corpus for logs and errors: ``bvh:bandai_namco`` (the root's folder),
    ``mix[bandai+cmu]``, or ``motion.name``."""
    name = str(motion_cfg.get("name"))
    if name == "mix" and isinstance(motion_cfg.get("corpora"), Mapping):
        return f"mix[{'+'.join(map(str, motion_cfg['corpora']))}]"
    if motion_cfg.get("root") is not None and name in ("bvh", "amass"):
        return f"{name}:{Path(str(motion_cfg['root'])).name}"
    return name


def describe_split(clips: Sequence[MotionClip], corpus: str, split: str, window: int) -> str:
    """One line: the split's clip count and minutes, and the clips it skips (shorter than the
    ``window``, so no whole window can be cut from them) with their lengths."""
    minutes = sum(c.duration for c in clips) / 60.0
    short = [c for c in clips if c.num_frames < window]
    line = f"motion={corpus} split {split}: {len(clips)} clips, {minutes:.1f} min"
    if not short:
        return f"{line}; none skipped (every clip is at least the {window}-frame window)"
    names = ", ".join(f"{c.name} ({c.num_frames} frames)" for c in short)
    return f"{line}; {len(short)} skipped, shorter than the {window}-frame window: {names}"


def corpus_files(motion_cfg: Mapping) -> list[tuple[str, Path, list[Path]]]:
    """(config key of the root, root, files) of every file-backed corpus of ``motion_cfg``
    (none for ``synthetic``; one per corpus of a ``mix``): what a run's data fingerprint
    hashes. BVH corpora list the files :func:`load_corpus` reads (compressed ones included)."""
    if motion_cfg.get("name") == "mix":
        return [
            (f"motion.corpora.{n}.corpus.root", root, files)
            for n, p in _mixture(motion_cfg).items()
            for _, root, files in corpus_files(p["corpus"])
        ]
    if motion_cfg.get("root") is None:
        return []
    root = Path(str(motion_cfg["root"]))
    if not root.exists():
        raise FileNotFoundError(f"motion.root={root}: no such file or folder")
    if root.is_file():
        return [("motion.root", root, [root])]
    pattern = str(motion_cfg.get("pattern", "**/*"))
    if motion_cfg.get("name") == "bvh":
        return [("motion.root", root, _files(root, pattern, "BVH"))]
    files = sorted(p for p in root.glob(pattern) if p.is_file())
    if not files:
        raise FileNotFoundError(f"motion.root={root}: no files match {pattern!r}")
    return [("motion.root", root, files)]
