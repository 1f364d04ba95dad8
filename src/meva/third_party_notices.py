"""The third-party notices meva's entry points silence, once per process, before Lightning loads.

- torch 2.13's pytree ``LeafSpec`` FutureWarning, raised inside Lightning 2.6 (not meva's code);
- Lightning's advertising tips (``💡 Tip: ... litlogger / litmodels``), logged at INFO on every
  Trainer.

Beside them, :func:`lightning_logs_through_root` makes Lightning's own lines print once under an
application's log handlers, and :data:`CHECKPOINT_DIR_WARNING` names the warning the training
stages filter around their ``fit`` (their checkpoint folders are the run store's).

Library code never changes the process's warning filters; ``src/run.py``, ``src/report.py`` and
the benchmark scripts call :func:`silence_third_party_notices`, and pytest's ``filterwarnings``
(pyproject.toml) does the same for the tests.
"""

from __future__ import annotations

import logging
import warnings

__all__ = [
    "CHECKPOINT_DIR_WARNING",
    "LEAFSPEC_WARNING",
    "LIGHTNING_TIP",
    "lightning_logs_through_root",
    "silence_third_party_notices",
]

LEAFSPEC_WARNING = r".*LeafSpec.*"
LIGHTNING_TIP = "💡 Tip:"
# Lightning's warning for a checkpoint folder that holds files before training: a stage's
# checkpoints live in its artifact folder, which the run store owns and has already written to
# (its config and manifest), or which holds the last.ckpt a resumed run starts from.
CHECKPOINT_DIR_WARNING = r"Checkpoint directory .* exists and is not empty"
_LIGHTNING_RANK_ZERO_LOGGER = "lightning.pytorch.utilities.rank_zero"


def _not_a_tip(record: logging.LogRecord) -> bool:
    return not str(record.msg).startswith(LIGHTNING_TIP)


def silence_third_party_notices() -> None:
    """Ignore the LeafSpec FutureWarning and drop Lightning's tips (idempotent)."""
    warnings.filterwarnings("ignore", message=LEAFSPEC_WARNING, category=FutureWarning)
    logger = logging.getLogger(_LIGHTNING_RANK_ZERO_LOGGER)
    if _not_a_tip not in logger.filters:
        logger.addFilter(_not_a_tip)


def lightning_logs_through_root() -> None:
    """Let Lightning's log lines reach the console once, through the application's handlers.

    On import, Lightning gives its ``lightning`` logger a console handler of its own and keeps
    it propagating, so under an application that configured the root logger (Hydra's job
    logging) each of its lines printed twice: once by that handler, once by the root's (the
    root's also writes the run's log file). Where the root logger has handlers, Lightning's own
    console handlers are removed (idempotent); where it has none, nothing changes and Lightning
    prints as it always does. Call it after Lightning is imported, before a Trainer logs.
    """
    if not logging.getLogger().hasHandlers():
        return
    for name in ("lightning", "lightning.pytorch", "lightning.fabric"):
        logger = logging.getLogger(name)
        for handler in list(logger.handlers):
            if type(handler) is logging.StreamHandler:  # Lightning's own console handlers
                logger.removeHandler(handler)
        logger.propagate = True
