"""The third-party notices meva's entry points silence, once per process, before Lightning loads.

- torch 2.13's pytree ``LeafSpec`` FutureWarning, raised inside Lightning 2.6 (not meva's code);
- Lightning's advertising tips (``💡 Tip: ... litlogger / litmodels``), logged at INFO on every
  Trainer.

Library code never changes the process's warning filters; ``src/run.py``, ``src/report.py`` and
the benchmark scripts call :func:`silence_third_party_notices`, and pytest's ``filterwarnings``
(pyproject.toml) does the same for the tests.
"""

from __future__ import annotations

import logging
import warnings

__all__ = ["LEAFSPEC_WARNING", "LIGHTNING_TIP", "silence_third_party_notices"]

LEAFSPEC_WARNING = r".*LeafSpec.*"
LIGHTNING_TIP = "💡 Tip:"
_LIGHTNING_RANK_ZERO_LOGGER = "lightning.pytorch.utilities.rank_zero"


def _not_a_tip(record: logging.LogRecord) -> bool:
    return not str(record.msg).startswith(LIGHTNING_TIP)


def silence_third_party_notices() -> None:
    """Ignore the LeafSpec FutureWarning and drop Lightning's tips (idempotent)."""
    warnings.filterwarnings("ignore", message=LEAFSPEC_WARNING, category=FutureWarning)
    logger = logging.getLogger(_LIGHTNING_RANK_ZERO_LOGGER)
    if _not_a_tip not in logger.filters:
        logger.addFilter(_not_a_tip)
