"""Atomic file writes: a temp file in the target's folder, fsync, then ``os.replace``.

A reader sees either the old file or the complete new one, never a partial file, even when the
writer raises or is killed mid-way (``os.replace`` is atomic within one file system). A writer
killed by SIGKILL can leave its temp file behind: temp names start with ``.`` and end with
``.tmp`` (:func:`is_temp_name`), so the store skips and cleans them.
"""

from __future__ import annotations

import contextlib
import os
import secrets
from collections.abc import Iterator
from pathlib import Path
from typing import IO

TEMP_SUFFIX = ".tmp"


def is_temp_name(name: str) -> bool:
    """Whether ``name`` (a file name, not a path) is one of :func:`atomic_write`'s temp files."""
    return name.startswith(".") and name.endswith(TEMP_SUFFIX)


@contextlib.contextmanager
def atomic_write(path: Path, mode: str = "wb") -> Iterator[IO]:
    """Open a temp file next to ``path``; on a clean exit it replaces ``path`` atomically.

    ``mode`` is ``'wb'`` (bytes) or ``'w'`` (UTF-8 text). If the body raises, the temp file is
    removed and ``path`` keeps its old content (or stays absent).
    """
    if mode not in ("wb", "w"):
        raise ValueError(f"mode: expected 'wb' or 'w', got {mode!r}")
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    temp = path.with_name(f".{path.name}.{secrets.token_hex(6)}{TEMP_SUFFIX}")
    fd = os.open(temp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o644)
    try:
        encoding = None if mode == "wb" else "utf-8"
        with os.fdopen(fd, mode, encoding=encoding) as stream:
            yield stream
            stream.flush()
            os.fsync(stream.fileno())
        os.replace(temp, path)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(temp)
        raise
    fsync_dir(path.parent)


def fsync_dir(folder: Path) -> None:
    """Flush a folder's entries (a rename or a new file) to disk, where the OS allows it."""
    try:
        fd = os.open(folder, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass  # some file systems cannot fsync a directory; the data itself was fsynced
    finally:
        os.close(fd)
