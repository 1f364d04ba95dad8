"""meva.checks: the shared scalar validators return plain numbers and name what they refuse."""

from __future__ import annotations

import math

import numpy as np
import pytest

from meva.checks import checked_int, checked_number


def test_checked_int_accepts_numpy_integers_and_refuses_bools_floats_and_small_values() -> None:
    assert checked_int(np.int64(3), "n") == 3 and type(checked_int(np.int64(3), "n")) is int
    assert checked_int(0, "overlap", minimum=0) == 0
    with pytest.raises(TypeError, match="window: expected an int, got bool"):
        checked_int(True, "window")
    with pytest.raises(TypeError, match="window: expected an int, got float"):
        checked_int(2.0, "window")
    with pytest.raises(ValueError, match="overlap: expected an int ≥ 0, got -1"):
        checked_int(-1, "overlap", minimum=0)


def test_checked_number_bounds_are_open_below_unless_inclusive_and_closed_above() -> None:
    assert checked_number(1, "ratio", high=1.0) == 1.0
    assert checked_number(0.0, "beta", low_inclusive=True) == 0.0
    with pytest.raises(ValueError, match=r"ratio: expected a value in \(0, 1\], got 0"):
        checked_number(0, "ratio", high=1.0)
    with pytest.raises(ValueError, match=r"ratio: expected a value in \(0, 1\], got 1.5"):
        checked_number(1.5, "ratio", high=1.0)
    with pytest.raises(ValueError, match="fps: expected a finite value > 0, got 0"):
        checked_number(0, "fps")
    with pytest.raises(ValueError, match="fps: expected a finite value > 0, got inf"):
        checked_number(math.inf, "fps")
    with pytest.raises(ValueError, match="beta: expected a finite value ≥ 0, got nan"):
        checked_number(math.nan, "beta", low_inclusive=True)
    with pytest.raises(TypeError, match="fps: expected a float, got str"):
        checked_number("30", "fps")
