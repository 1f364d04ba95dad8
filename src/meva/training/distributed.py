"""Multi-process (DDP) runs: which process is a follower, and how a follower waits for rank 0.

Lightning's plain ``ddp`` strategy starts ``python src/run.py ...`` again once per extra device
(its subprocess launcher, at rank 0's first ``fit``), with ``LOCAL_RANK=1, 2, …`` (and
``NODE_RANK``, ``WORLD_SIZE``) in the environment and Hydra overrides for the run folder. That
copy runs the whole pipeline again. It is a **follower**: it must train alongside rank 0 (every
rank takes part in every ``fit``, in the same order) but it never touches the run store, which
rank 0 owns (:func:`meva.pipeline.run`).

A process is a follower when any of ``RANK`` (torchrun and most launchers: the global rank),
``SLURM_PROCID`` (srun with several tasks), ``NODE_RANK`` or ``LOCAL_RANK`` (Lightning's
launcher) is a positive integer. Rank 0 is never one: under torchrun it has ``RANK=0`` and
``LOCAL_RANK=0``, and Lightning sets ``LOCAL_RANK=0`` in rank 0's own environment only when it
launches the others.
"""

from __future__ import annotations

import logging
import os
import time
from collections.abc import Mapping
from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:  # the pipeline imports this module; keep `stage=plan` free of Lightning
    import lightning

__all__ = ["RANK0_WAIT_S", "RANK_VARIABLES", "follower_reason", "is_follower", "wait_for_rank0",
           "writes_stage_files"]  # fmt: skip

log = logging.getLogger(__name__)

RANK_VARIABLES = ("RANK", "SLURM_PROCID", "NODE_RANK", "LOCAL_RANK")
RANK0_WAIT_S = 6 * 3600.0
"""How long a follower waits for a file of rank 0 (rank 0 evaluating a model after ``fit``)."""


def follower_reason(environ: Mapping[str, str] | None = None) -> str | None:
    """``"<VARIABLE>=<value>"`` naming why this process is a non-zero DDP rank, else ``None``.

    ``environ`` defaults to ``os.environ``; a rank variable that is not an integer raises a
    ``ValueError`` naming it.
    """
    env = os.environ if environ is None else environ
    for name in RANK_VARIABLES:
        text = env.get(name, "").strip()
        if not text:
            continue
        try:
            value = int(text)
        except ValueError:
            raise ValueError(
                f"environment variable {name}={text!r}: expected a process rank (an integer)"
            ) from None
        if value > 0:
            return f"{name}={value}"
    return None


def is_follower() -> bool:
    """Whether this process is a non-zero rank of a DDP run (see the module docstring)."""
    return follower_reason() is not None


def writes_stage_files(trainer: lightning.Trainer) -> bool:
    """Whether this process writes a stage's own files (metrics, exports, tables): rank 0 only.

    Lightning already saves checkpoints and logs on rank 0 only; everything a stage writes
    itself, and any evaluation it runs after ``fit`` (which needs no peers), is rank 0's.
    """
    return trainer.is_global_zero and not is_follower()


def wait_for_rank0(
    path: Path,
    what: str,
    leader_pid: int | None = None,
    timeout_s: float = RANK0_WAIT_S,
    poll_s: float = 1.0,
) -> None:
    """Block until rank 0 has written ``path`` (``what`` names it in messages).

    Raises ``RuntimeError`` when ``leader_pid`` (the follower's parent under Lightning's launcher,
    i.e. rank 0) is no longer this process's parent (rank 0 exited before writing it), and
    ``TimeoutError`` after ``timeout_s`` seconds.
    """
    path = Path(path)
    started = time.monotonic()
    logged = False
    while not path.exists():
        if leader_pid is not None and os.getppid() != leader_pid:
            raise RuntimeError(
                f"process {leader_pid} (this follower's parent: rank 0 under Lightning's "
                f"launcher) exited before rank 0 wrote {what} ({path}); see rank 0's log"
            )
        waited = time.monotonic() - started
        if waited >= timeout_s:
            raise TimeoutError(
                f"waited {waited:.0f} s for rank 0 to write {what} ({path}); rank 0 is stuck or "
                f"failed (the limit is meva.training.distributed.RANK0_WAIT_S = {timeout_s:.0f} s)"
            )
        if not logged:
            log.info("Waiting for rank 0 to write %s (%s)", what, path)
            logged = True
        time.sleep(poll_s)
