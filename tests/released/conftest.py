"""The released files rebuilt once per session from the official parity fixture."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from official_fixture import official_outputs, released_files


@pytest.fixture(scope="session")
def official() -> dict[str, np.ndarray]:
    return official_outputs()


@pytest.fixture(scope="session")
def files(official, tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    return released_files(tmp_path_factory.mktemp("released"))
