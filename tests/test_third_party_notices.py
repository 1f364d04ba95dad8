"""The entry points' notice filters: the LeafSpec FutureWarning and Lightning's tips only."""

from __future__ import annotations

import logging
import warnings

import pytest

from meva.third_party_notices import silence_third_party_notices


def test_only_the_named_notices_are_silenced(caplog: pytest.LogCaptureFixture) -> None:
    logger = logging.getLogger("lightning.pytorch.utilities.rank_zero")
    # Importing src/report.py (tests/report) already installed the filter in this process.
    before = [f for f in logger.filters if getattr(f, "__name__", "") != "_not_a_tip"]
    logger.filters[:] = before
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        silence_third_party_notices()
        silence_third_party_notices()  # idempotent: one filter, not two
        warnings.warn("LeafSpec is deprecated", FutureWarning, stacklevel=1)
        warnings.warn("something else", FutureWarning, stacklevel=1)
    try:
        assert [str(w.message) for w in caught] == ["something else"]
        assert len(logger.filters) == len(before) + 1
        with caplog.at_level(logging.INFO, logger=logger.name):
            logger.info("💡 Tip: For seamless cloud logging, try installing litlogger")
            logger.info("GPU available: False")
        assert [r.getMessage() for r in caplog.records] == ["GPU available: False"]
    finally:
        logger.filters[:] = before
