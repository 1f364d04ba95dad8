"""BVH files: the parser (hierarchy, offsets, per-joint channels, End Sites) and forward kinematics.

Conventions of the format, as this module reads them:

- Column vectors: a joint's local rotation ``R`` maps its own frame into its parent's,
  ``x_parent = R @ x_local + t``.
- Each joint's ``CHANNELS`` line fixes its own order. The rotation channels, read left to
  right, compose as *intrinsic* rotations in that order: ``Zrotation Xrotation Yrotation`` means
  ``R = Rz(z) @ Rx(x) @ Ry(y)``, i.e. scipy ``Rotation.from_euler("ZXY", [z, x, y],
  degrees=True)`` (uppercase = intrinsic). Angles are in degrees.
- A joint's translation in its parent frame is its ``OFFSET``; where the joint has position
  channels, each channel replaces the matching ``OFFSET`` component (the usual reading: the
  root's position channels are its position in the world).
- Parents precede their children in file order, so joint ``j``'s parent index is ``< j``.
- A file may be compressed: ``.bvh.xz``, ``.bvh.gz`` and ``.bvh.bz2`` are decompressed with the
  standard library (:func:`read_bvh_text`); a truncated or corrupt archive is a ``ValueError``
  naming the file.

Reading a file *as a motion clip* (retargeted to SMPL-24) is :func:`meva.motion.retarget.load_bvh`:
this module knows the format only, so it depends on nothing else in meva.
"""

from __future__ import annotations

import bz2
import gzip
import lzma
import os
import zlib
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

__all__ = [
    "BVH_SUFFIXES",
    "BvhJoint",
    "BvhMotion",
    "BvhSkeleton",
    "bvh_stem",
    "decompress_bvh",
    "end_site_positions",
    "forward_kinematics",
    "is_bvh_file",
    "local_rotations",
    "local_translations",
    "parse_bvh",
    "read_bvh",
    "read_bvh_text",
]

_ROTATION_CHANNELS = {"Xrotation": "X", "Yrotation": "Y", "Zrotation": "Z"}
_POSITION_CHANNELS = {"Xposition": 0, "Yposition": 1, "Zposition": 2}
# Compression suffix → (format name, decompressor of the whole file's bytes).
_DECOMPRESSORS = {".xz": ("xz", lzma.decompress), ".gz": ("gzip", gzip.decompress),
                  ".bz2": ("bzip2", bz2.decompress)}  # fmt: skip
BVH_SUFFIXES: tuple[str, ...] = (".bvh", *(f".bvh{s}" for s in _DECOMPRESSORS))


def is_bvh_file(path: str | os.PathLike) -> bool:
    """Whether ``path`` is named like a BVH file, plain or compressed (see :data:`BVH_SUFFIXES`)."""
    return Path(path).name.lower().endswith(BVH_SUFFIXES)


def bvh_stem(path: str | os.PathLike) -> str:
    """The clip name of a BVH file: its name without ``.bvh`` and a compression suffix
    (``02_01.bvh`` and ``02_01.bvh.xz`` are both ``02_01``)."""
    name = Path(path).name
    for suffix in sorted(BVH_SUFFIXES, key=len, reverse=True):
        if name.lower().endswith(suffix):
            return name[: -len(suffix)]
    return Path(path).stem


@dataclass(frozen=True)
class BvhJoint:
    """One joint: ``name``, ``parent`` index (-1 for the root), ``offset`` (3,) in file units,
    ``channels`` as written (e.g. ``("Zrotation", "Xrotation", "Yrotation")``), and
    ``end_site`` (3,), the offset of its End Site child, or None."""

    name: str
    parent: int
    offset: np.ndarray
    channels: tuple[str, ...]
    end_site: np.ndarray | None = None

    @property
    def rotation_order(self) -> str:
        """The intrinsic Euler order of the rotation channels, e.g. ``"ZXY"`` (may be empty)."""
        return "".join(_ROTATION_CHANNELS[c] for c in self.channels if c in _ROTATION_CHANNELS)


@dataclass(frozen=True)
class BvhSkeleton:
    """The HIERARCHY section: joints in file order (parents first)."""

    joints: tuple[BvhJoint, ...]

    @property
    def names(self) -> list[str]:
        return [j.name for j in self.joints]

    @property
    def parents(self) -> np.ndarray:
        return np.array([j.parent for j in self.joints], dtype=np.int64)

    @property
    def offsets(self) -> np.ndarray:
        """(J, 3) offsets in file units."""
        return np.stack([j.offset for j in self.joints])

    @property
    def num_channels(self) -> int:
        return sum(len(j.channels) for j in self.joints)

    def index(self, name: str) -> int:
        """Index of the joint called ``name`` (exact, case-sensitive); ValueError if absent."""
        for i, joint in enumerate(self.joints):
            if joint.name == name:
                return i
        raise ValueError(f"BVH skeleton has no joint named {name!r}")

    def children(self, joint: int) -> list[int]:
        """Direct children of ``joint``, in file order."""
        return [i for i, j in enumerate(self.joints) if j.parent == joint]

    def rest_positions(self) -> np.ndarray:
        """(J, 3) joint positions with every channel at zero (the skeleton's rest pose)."""
        pos = np.zeros((len(self.joints), 3))
        for i, joint in enumerate(self.joints):
            pos[i] = joint.offset if joint.parent < 0 else pos[joint.parent] + joint.offset
        return pos


@dataclass(frozen=True)
class BvhMotion:
    """A parsed BVH file: its skeleton, ``values`` (T, C) channel values in file order
    (degrees, file units), ``frame_time`` in seconds, and the ``path`` it came from."""

    skeleton: BvhSkeleton
    values: np.ndarray
    frame_time: float
    path: str

    @property
    def fps(self) -> float:
        """``1 / frame_time``, snapped to the nearest integer when within 1e-4 of it relatively
        (files print the frame time rounded: 0.0083333 s is 120 fps)."""
        fps = 1.0 / self.frame_time
        nearest = round(fps)
        return float(nearest) if nearest and abs(fps - nearest) < 1e-4 * fps else fps

    @property
    def num_frames(self) -> int:
        return int(self.values.shape[0])

    def channel_slices(self) -> list[slice]:
        """For each joint, the slice of ``values`` columns holding its channels."""
        out, start = [], 0
        for joint in self.skeleton.joints:
            out.append(slice(start, start + len(joint.channels)))
            start += len(joint.channels)
        return out


class _Tokens:
    """A cursor over whitespace-separated tokens that reports the file and what it expected."""

    def __init__(self, tokens: list[str], where: str) -> None:
        self.tokens, self.pos, self.where = tokens, 0, where

    def next(self, expected: str) -> str:
        if self.pos >= len(self.tokens):
            raise ValueError(
                f"{self.where}: truncated hierarchy: file ends where {expected} was expected"
            )
        token = self.tokens[self.pos]
        self.pos += 1
        return token

    def expect(self, literal: str) -> None:
        token = self.next(repr(literal))
        if token != literal:
            raise ValueError(
                f"{self.where}: malformed hierarchy: expected {literal!r}, "
                f"got {token!r} (token {self.pos})"
            )

    def floats(self, n: int, what: str) -> np.ndarray:
        vals = [self.next(what) for _ in range(n)]
        try:
            return np.array([float(v) for v in vals])
        except ValueError:
            raise ValueError(f"{self.where}: malformed {what}: {' '.join(vals)!r}") from None


def _parse_joint(tok: _Tokens, name: str, parent: int, joints: list[BvhJoint]) -> None:
    """Parse one ``{ OFFSET … CHANNELS … children }`` block, appending joints in file order."""
    tok.expect("{")
    tok.expect("OFFSET")
    offset = tok.floats(3, f"OFFSET of joint {name!r}")
    tok.expect("CHANNELS")
    count_token = tok.next(f"channel count of joint {name!r}")
    if not count_token.isdigit():
        raise ValueError(f"{tok.where}: joint {name!r}: bad channel count {count_token!r}")
    channels = tuple(tok.next(f"a channel name of joint {name!r}") for _ in range(int(count_token)))
    for c in channels:
        if c not in _ROTATION_CHANNELS and c not in _POSITION_CHANNELS:
            raise ValueError(
                f"{tok.where}: joint {name!r}: unknown channel {c!r} (expected "
                "X/Y/Z rotation or position)"
            )
    index = len(joints)
    joints.append(BvhJoint(name=name, parent=parent, offset=offset, channels=channels))
    end_site = None
    while True:
        token = tok.next(f"'JOINT', 'End Site' or '}}' inside joint {name!r}")
        if token == "}":
            break
        if token == "JOINT":
            _parse_joint(tok, tok.next("a joint name"), index, joints)
        elif token == "End":
            tok.expect("Site")
            tok.expect("{")
            tok.expect("OFFSET")
            end_site = tok.floats(3, f"End Site OFFSET of joint {name!r}")
            tok.expect("}")
        else:
            raise ValueError(
                f"{tok.where}: malformed hierarchy inside joint {name!r}: unexpected {token!r}"
            )
    if end_site is not None:
        joints[index] = BvhJoint(name, parent, offset, channels, end_site)


def _parse_motion_header(lines: list[str], where: str) -> tuple[int, float, int]:
    """Read ``Frames:`` and ``Frame Time:``; return (frames, frame_time, first data line)."""
    header: dict[str, str] = {}
    i = 0
    for key in ("Frames:", "Frame Time:"):
        while i < len(lines) and not lines[i].strip():
            i += 1
        if i >= len(lines) or not lines[i].strip().startswith(key):
            raise ValueError(f"{where}: truncated or malformed MOTION section: expected {key!r}")
        header[key] = lines[i].strip()[len(key) :].strip()
        i += 1
    try:
        frames, frame_time = int(header["Frames:"]), float(header["Frame Time:"])
    except ValueError:
        raise ValueError(f"{where}: malformed MOTION header {header}") from None
    if frames < 1 or not frame_time > 0:
        raise ValueError(
            f"{where}: MOTION header needs Frames >= 1 and Frame Time > 0, got "
            f"{frames} and {frame_time}"
        )
    return frames, frame_time, i


def parse_bvh(text: str, where: str = "<string>") -> BvhMotion:
    """Parse BVH ``text``; errors name ``where`` (a file name) and what is wrong."""
    head, sep, tail = text.partition("MOTION")
    if not sep:
        raise ValueError(f"{where}: not a BVH file or truncated: no MOTION section")
    tok = _Tokens(head.replace("{", " { ").replace("}", " } ").split(), where)
    tok.expect("HIERARCHY")
    tok.expect("ROOT")
    joints: list[BvhJoint] = []
    _parse_joint(tok, tok.next("the root joint's name"), -1, joints)
    if tok.pos != len(tok.tokens):
        raise ValueError(
            f"{where}: unexpected {tok.tokens[tok.pos]!r} after the root joint "
            "(only one ROOT is supported)"
        )
    skeleton = BvhSkeleton(tuple(joints))
    frames, frame_time, first = _parse_motion_header(tail.splitlines()[1:], where)
    data = "\n".join(tail.splitlines()[1:][first:])
    try:
        values = np.array(data.split(), dtype=np.float64)
    except ValueError as err:
        raise ValueError(f"{where}: non-numeric value in the MOTION data ({err})") from None
    channels = skeleton.num_channels
    if values.size != frames * channels:
        whole = values.size // max(channels, 1)
        problem = "truncated" if values.size < frames * channels else "has extra values"
        raise ValueError(
            f"{where}: MOTION data {problem}: the header says {frames} frames of "
            f"{channels} channels ({frames * channels} values), the file holds "
            f"{values.size} ({whole} whole frames)"
        )
    values = values.reshape(frames, channels)
    bad = ~np.isfinite(values)
    if bad.any():
        frame, column = np.argwhere(bad)[0]
        raise ValueError(
            f"{where}: MOTION data contains NaN or infinite values ({int(bad.sum())} "
            f"values, first at frame {frame}, channel {column})"
        )
    return BvhMotion(skeleton=skeleton, values=values, frame_time=frame_time, path=where)


def decompress_bvh(content: bytes, path: str | os.PathLike) -> str:
    """The BVH text of a file's raw ``content``, decompressed by the suffix of ``path``
    (``.xz``, ``.gz``, ``.bz2``; anything else is read as it is); a truncated or corrupt
    archive raises a ValueError naming ``path``."""
    suffix = Path(path).suffix.lower()
    if suffix in _DECOMPRESSORS:
        kind, decompress = _DECOMPRESSORS[suffix]
        try:
            content = decompress(content)
        except (lzma.LZMAError, OSError, EOFError, ValueError, zlib.error) as err:
            raise ValueError(
                f"{path}: truncated or corrupt {kind} file, cannot decompress it ({err})"
            ) from None
    return content.decode("utf-8", errors="replace")


def read_bvh_text(path: str | os.PathLike) -> str:
    """The text of the BVH file at ``path``, plain or compressed (FileNotFoundError if absent)."""
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"BVH file not found: {path}")
    return decompress_bvh(path.read_bytes(), path)


def read_bvh(path: str | os.PathLike) -> BvhMotion:
    """Read and parse the BVH file at ``path``, plain or compressed (``.bvh.xz``, ``.bvh.gz``,
    ``.bvh.bz2``); FileNotFoundError if it does not exist."""
    return parse_bvh(read_bvh_text(path), where=str(path))


def local_rotations(motion: BvhMotion) -> np.ndarray:
    """(T, J, 3, 3) local rotation of every joint, honouring each joint's channel order.

    Joints sharing an Euler order are converted in one scipy call.
    """
    skeleton = motion.skeleton
    num_frames, num_joints = motion.num_frames, len(skeleton.joints)
    out = np.broadcast_to(np.eye(3), (num_frames, num_joints, 3, 3)).copy()
    groups: dict[str, list[tuple[int, list[int]]]] = {}
    for j, (joint, sl) in enumerate(zip(skeleton.joints, motion.channel_slices(), strict=True)):
        cols = [sl.start + k for k, c in enumerate(joint.channels) if c in _ROTATION_CHANNELS]
        if cols:
            groups.setdefault(joint.rotation_order, []).append((j, cols))
    for order, members in groups.items():
        idx = [j for j, _ in members]
        angles = np.stack([motion.values[:, cols] for _, cols in members], axis=1)  # (T, G, k)
        mats = Rotation.from_euler(order, angles.reshape(-1, len(order)), degrees=True).as_matrix()
        out[:, idx] = mats.reshape(num_frames, len(idx), 3, 3)
    return out


def local_translations(motion: BvhMotion) -> np.ndarray:
    """(T, J, 3) translation of every joint in its parent's frame (OFFSET, position channels)."""
    skeleton = motion.skeleton
    out = np.broadcast_to(skeleton.offsets, (motion.num_frames, len(skeleton.joints), 3)).copy()
    for j, (joint, sl) in enumerate(zip(skeleton.joints, motion.channel_slices(), strict=True)):
        for k, c in enumerate(joint.channels):
            if c in _POSITION_CHANNELS:
                out[:, j, _POSITION_CHANNELS[c]] = motion.values[:, sl.start + k]
    return out


def forward_kinematics(motion: BvhMotion) -> tuple[np.ndarray, np.ndarray]:
    """Global rotations (T, J, 3, 3) and positions (T, J, 3) (file units) of every joint."""
    parents = motion.skeleton.parents
    local_r, local_t = local_rotations(motion), local_translations(motion)
    glob_r, glob_p = np.empty_like(local_r), np.empty_like(local_t)
    for j, p in enumerate(parents):
        if p < 0:
            glob_r[:, j], glob_p[:, j] = local_r[:, j], local_t[:, j]
        else:
            glob_r[:, j] = glob_r[:, p] @ local_r[:, j]
            glob_p[:, j] = glob_p[:, p] + np.einsum("tab,tb->ta", glob_r[:, p], local_t[:, j])
    return glob_r, glob_p


def end_site_positions(
    skeleton: BvhSkeleton, global_rot: np.ndarray, positions: np.ndarray
) -> np.ndarray:
    """(T, E, 3) positions of the End Sites (in joint order), from :func:`forward_kinematics`."""
    ends = [
        (j, joint.end_site) for j, joint in enumerate(skeleton.joints) if joint.end_site is not None
    ]
    if not ends:
        return np.zeros((positions.shape[0], 0, 3))
    idx = [j for j, _ in ends]
    offsets = np.stack([e for _, e in ends])
    return positions[:, idx] + np.einsum("tkab,kb->tka", global_rot[:, idx], offsets)
