"""Helpers of the video tests: writers of files in the exact formats of the real data, toy clips."""

from __future__ import annotations

import pickle
import struct
from pathlib import Path
from typing import Any, ClassVar

import joblib
import numpy as np

from meva.motion.clip import MotionClip


class Py2Pickler(pickle._Pickler):
    """Writes pickles as Python 2 did (protocol 2): every string as a py2 ``str`` (BINSTRING, raw
    bytes), numpy under its ``numpy.core`` name. Loading needs ``encoding="latin1"``, as 3DPW's."""

    def _write_binstring(self, data: bytes) -> None:
        if len(data) < 256:
            self.write(pickle.SHORT_BINSTRING + bytes([len(data)]) + data)
        else:
            self.write(pickle.BINSTRING + struct.pack("<i", len(data)) + data)

    def save_bytes(self, obj: bytes) -> None:
        self._write_binstring(obj)
        self.memoize(obj)

    def save_str(self, obj: str) -> None:
        self._write_binstring(obj.encode("latin1"))
        self.memoize(obj)

    dispatch: ClassVar[dict] = dict(pickle._Pickler.dispatch)
    dispatch[bytes] = save_bytes
    dispatch[str] = save_str

    def save_global(self, obj: Any, name: str | None = None) -> None:
        module = getattr(obj, "__module__", "")
        if module.startswith("numpy._core"):
            qual = name or obj.__qualname__
            self.write(
                pickle.GLOBAL + f"numpy.core{module[len('numpy._core') :]}\n{qual}\n".encode()
            )
            self.memoize(obj)
            return
        super().save_global(obj, name)


def write_py2_pickle(obj: Any, path: Path) -> Path:
    with path.open("wb") as f:
        Py2Pickler(f, protocol=2).dump(obj)
    return path


def write_vibe_db(path: Path, db: dict[str, Any], compress: int | tuple = 0) -> Path:
    joblib.dump(db, path, compress=compress)
    return path


def toy_clip(T: int = 120, seed: int = 0, subject: str = "s1", name: str = "c1") -> MotionClip:
    """A smooth, plausible-range clip: sinusoidal joint angles, a slow walk along +x."""
    rng = np.random.default_rng(seed)
    t = np.arange(T) / 30.0
    poses = np.zeros((T, 24, 3))
    freq = rng.uniform(0.3, 1.5, size=(24, 3))
    phase = rng.uniform(0, 2 * np.pi, size=(24, 3))
    poses[:, 1:] = 0.3 * np.sin(2 * np.pi * freq[1:] * t[:, None, None] + phase[1:])
    poses[:, 0] = [0.0, rng.uniform(-3, 3), 0.0]
    trans = np.stack([0.6 * t, np.full(T, 0.95), 0.1 * np.sin(t)], axis=1)
    return MotionClip(poses=poses, trans=trans, fps=30.0, source="toy", subject=subject, name=name)
