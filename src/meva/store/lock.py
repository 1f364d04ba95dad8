"""An inter-process exclusive file lock (``fcntl.flock``) with a timeout.

Why flock: the kernel releases the lock when its holder exits, however it exits (SIGKILL, OOM,
a crashed node process), so a killed run never leaves a stale lock behind. The lock file itself
is never deleted (deleting it would let a third process lock a fresh inode while a second one
still waits on the old). The holder writes its pid into the file, for the waiting message only.

Limits: POSIX only (no Windows); on network file systems flock is only as reliable as the mount
(local disks, NFSv4 and Lustre with ``flock`` mount option are fine). Locks belong to an open file,
so the same process taking the same lock twice through two ``FileLock`` objects waits for itself.
"""

from __future__ import annotations

import fcntl
import logging
import os
import time
from pathlib import Path
from types import TracebackType

log = logging.getLogger(__name__)


class LockTimeoutError(TimeoutError):
    """The lock stayed held by another process for longer than the timeout."""


class FileLock:
    """Exclusive lock on ``path`` (created with its parent folders), used as a context manager.

    Args:
        path: the lock file.
        timeout: seconds to wait before raising :class:`LockTimeoutError`; ``None`` waits forever.
        poll_interval: seconds between attempts while waiting.
        report_every: seconds between "still waiting" log messages.
    """

    def __init__(
        self,
        path: Path,
        timeout: float | None = None,
        poll_interval: float = 0.05,
        report_every: float = 60.0,
    ) -> None:
        if timeout is not None and timeout < 0:
            raise ValueError(f"timeout: expected None or seconds >= 0, got {timeout!r}")
        if poll_interval <= 0:
            raise ValueError(f"poll_interval: expected seconds > 0, got {poll_interval!r}")
        self.path = Path(path)
        self.timeout = timeout
        self.poll_interval = poll_interval
        self.report_every = report_every
        self._fd: int | None = None

    @property
    def held(self) -> bool:
        """Whether this object holds the lock now."""
        return self._fd is not None

    def acquire(self) -> None:
        """Take the lock, waiting up to ``timeout`` seconds."""
        if self._fd is not None:
            raise RuntimeError(f"lock {self.path} is already held by this FileLock")
        self.path.parent.mkdir(parents=True, exist_ok=True)
        fd = os.open(self.path, os.O_RDWR | os.O_CREAT, 0o644)
        start = last_report = time.monotonic()
        try:
            while not _try_flock(fd):
                now = time.monotonic()
                if self.timeout is not None and now - start >= self.timeout:
                    raise LockTimeoutError(
                        f"could not lock {self.path} within {self.timeout:g} s: it is held by "
                        f"{_holder(fd)}; wait for that run to finish, or stop it"
                    )
                if now - last_report >= self.report_every:
                    log.info("waiting for lock %s (held by %s)", self.path, _holder(fd))
                    last_report = now
                time.sleep(self.poll_interval)
            os.ftruncate(fd, 0)
            os.pwrite(fd, f"{os.getpid()}\n".encode(), 0)
        except BaseException:
            os.close(fd)
            raise
        self._fd = fd

    def release(self) -> None:
        """Release the lock (a no-op when not held)."""
        if self._fd is None:
            return
        fd, self._fd = self._fd, None
        try:
            fcntl.flock(fd, fcntl.LOCK_UN)
        finally:
            os.close(fd)

    def __enter__(self) -> FileLock:
        self.acquire()
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        traceback: TracebackType | None,
    ) -> None:
        self.release()


def _try_flock(fd: int) -> bool:
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        return False
    return True


def _holder(fd: int) -> str:
    text = os.pread(fd, 32, 0).decode(errors="replace").strip()
    return f"pid {text}" if text.isdigit() else "another process"
