"""On-disk cache of converted motion clips, one ``.npz`` per clip, written atomically.

The key is a SHA-256 over the source file's bytes, the converter's version string and its
settings (JSON, sorted keys), so an edited file, a new converter or a different mapping never
returns a stale clip. Files are written to a temporary name in the same folder and renamed into
place (``os.replace``), so a crash never leaves a half-written entry under a valid key. An entry
that cannot be read is reported in the log and recomputed.
"""

from __future__ import annotations

import hashlib
import json
import logging
import os
import tempfile
from collections.abc import Mapping
from pathlib import Path

import numpy as np

from meva.motion.clip import MotionClip

log = logging.getLogger(__name__)

__all__ = ["ClipCache"]


class ClipCache:
    """A folder of cached clips: ``root/<key>.npz``."""

    def __init__(self, root: str | os.PathLike) -> None:
        self.root = Path(root)

    @staticmethod
    def key(content: bytes, version: str, settings: Mapping[str, object]) -> str:
        """Hex key over the source bytes, the converter ``version`` and its ``settings``."""
        digest = hashlib.sha256()
        digest.update(hashlib.sha256(content).digest())
        digest.update(version.encode())
        digest.update(json.dumps(settings, sort_keys=True, default=str).encode())
        return digest.hexdigest()[:32]

    def path(self, key: str) -> Path:
        return self.root / f"{key}.npz"

    def load(self, key: str) -> MotionClip | None:
        """The cached clip for ``key``, or None when absent or unreadable (logged)."""
        path = self.path(key)
        if not path.is_file():
            return None
        try:
            with np.load(path, allow_pickle=False) as data:
                betas = data["betas"] if "betas" in data.files else None
                return MotionClip(
                    poses=data["poses"],
                    trans=data["trans"],
                    fps=float(data["fps"]),
                    source=str(data["source"]),
                    subject=str(data["subject"]),
                    name=str(data["name"]),
                    betas=betas,
                )
        except (OSError, KeyError, ValueError) as err:
            log.warning("Ignoring unreadable cache entry %s (%s); recomputing", path, err)
            return None

    def store(self, key: str, clip: MotionClip) -> Path:
        """Write ``clip`` under ``key`` atomically; return the file's path."""
        self.root.mkdir(parents=True, exist_ok=True)
        arrays: dict[str, np.ndarray] = {
            "poses": clip.poses,
            "trans": clip.trans,
            "fps": np.float64(clip.fps),
            "source": np.str_(clip.source),
            "subject": np.str_(clip.subject),
            "name": np.str_(clip.name),
        }
        if clip.betas is not None:
            arrays["betas"] = np.asarray(clip.betas)
        fd, tmp = tempfile.mkstemp(dir=self.root, prefix=f".{key}.", suffix=".tmp")
        try:
            with os.fdopen(fd, "wb") as f:
                np.savez(f, **arrays)
                f.flush()
                os.fsync(f.fileno())
            os.replace(tmp, self.path(key))
        except BaseException:
            Path(tmp).unlink(missing_ok=True)
            raise
        return self.path(key)
