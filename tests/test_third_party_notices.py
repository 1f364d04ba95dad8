"""The entry points' notice filters: the LeafSpec FutureWarning and Lightning's tips only."""

from __future__ import annotations

import io
import logging
import warnings

import pytest

from meva.third_party_notices import lightning_logs_through_root, silence_third_party_notices


def test_only_the_named_notices_are_silenced(caplog: pytest.LogCaptureFixture) -> None:
    logger = logging.getLogger("lightning.pytorch.utilities.rank_zero")
    before = list(logger.filters)
    logger.filters[:] = []  # an entry point imported earlier in the session may have set it
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        silence_third_party_notices()
        silence_third_party_notices()  # idempotent: one filter, not two
        warnings.warn("LeafSpec is deprecated", FutureWarning, stacklevel=1)
        warnings.warn("something else", FutureWarning, stacklevel=1)
    try:
        assert [str(w.message) for w in caught] == ["something else"]
        assert len(logger.filters) == 1
        with caplog.at_level(logging.INFO, logger=logger.name):
            logger.info("💡 Tip: For seamless cloud logging, try installing litlogger")
            logger.info("GPU available: False")
        assert [r.getMessage() for r in caplog.records] == ["GPU available: False"]
    finally:
        logger.filters[:] = before


def _saved(logger: logging.Logger) -> tuple[list[logging.Handler], bool, int]:
    return list(logger.handlers), logger.propagate, logger.level


def _restore(logger: logging.Logger, saved: tuple[list[logging.Handler], bool, int]) -> None:
    logger.handlers[:], logger.propagate, logger.level = saved[0], saved[1], saved[2]


def test_lightning_lines_print_once_under_the_applications_handlers() -> None:
    import lightning  # noqa: F401  (its import gives the "lightning" logger a console handler)

    root, lightning_logger = logging.getLogger(), logging.getLogger("lightning")
    names = ("lightning", "lightning.pytorch", "lightning.fabric")
    saved = {name: _saved(logging.getLogger(name)) for name in names}
    saved_root = _saved(root)
    app_stream, own_stream = io.StringIO(), io.StringIO()
    app = logging.StreamHandler(app_stream)  # the application's (Hydra's) root handler
    own = logging.StreamHandler(own_stream)  # stands in for Lightning's own console handler
    try:
        root.handlers[:] = [app]
        lightning_logger.handlers[:] = [own]
        lightning_logger.setLevel(logging.INFO)
        emit = logging.getLogger("lightning.pytorch.utilities.rank_zero")
        emit.info("GPU available: False")
        assert (app_stream.getvalue(), own_stream.getvalue()) == (
            "GPU available: False\n", "GPU available: False\n")  # twice before  # fmt: skip
        lightning_logs_through_root()
        lightning_logs_through_root()  # idempotent
        emit.info("TPU available: False")
        assert app_stream.getvalue().count("TPU available") == 1
        assert "TPU" not in own_stream.getvalue() and own not in lightning_logger.handlers
    finally:
        for name in names:
            _restore(logging.getLogger(name), saved[name])
        _restore(root, saved_root)


def test_without_application_handlers_lightning_keeps_its_own() -> None:
    root, lightning_logger = logging.getLogger(), logging.getLogger("lightning")
    saved_root, saved = _saved(root), _saved(lightning_logger)
    own = logging.StreamHandler(io.StringIO())
    try:
        root.handlers[:] = []
        lightning_logger.handlers[:] = [own]
        lightning_logs_through_root()
        assert lightning_logger.handlers == [own]
    finally:
        _restore(lightning_logger, saved)
        _restore(root, saved_root)
