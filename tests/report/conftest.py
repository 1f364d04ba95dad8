"""Report tests: make the helper module (``report_fixtures``) importable, and the composer."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

_HERE = str(Path(__file__).resolve().parent)
if _HERE not in sys.path:
    sys.path.insert(0, _HERE)

from report_fixtures import ROOT  # noqa: E402

from meva.report.compose import RowComposer  # noqa: E402


@pytest.fixture
def composer(tmp_path: Path) -> RowComposer:
    """Rows composed over conf/ at quickstart sizes; the run store is ``tmp_path/runs``."""
    return RowComposer(ROOT, "quickstart", [f"paths.root_dir={tmp_path}"])
