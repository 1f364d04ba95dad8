"""Suite-wide test policy: in-process tests resolve ``precision=auto`` to fp32.

Most tests compare a stage's numbers with a direct fp32 computation, so they run the fp32 path
whatever the CPU; the mixed-precision path is tested where a test asks for
``precision=bf16-mixed`` (tests/test_precision.py), and the end-to-end runs spawned as
subprocesses resolve ``auto`` for the machine they run on.
"""

from __future__ import annotations

from collections.abc import Iterator

import pytest

import meva.precision


@pytest.fixture(autouse=True, scope="session")
def _auto_precision_is_fp32() -> Iterator[None]:
    """Session-wide, so module-scoped fixtures that train a model see it too."""
    with pytest.MonkeyPatch.context() as patch:
        patch.setattr(meva.precision, "hardware_bf16", lambda device_type="cpu": False)
        yield
