"""Checked scalar settings: the type-then-range validation that configured classes share.

Each function returns the value as a plain Python number and names the setting when it refuses
one: ``TypeError`` for the wrong type (``bool`` is never a number here), ``ValueError`` for a
value out of range.
"""

from __future__ import annotations

import math
import numbers

__all__ = ["checked_int", "checked_number"]


def checked_int(value: object, name: str, minimum: int = 1) -> int:
    """``value`` as an ``int`` ≥ ``minimum`` (numpy integers accepted)."""
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        raise TypeError(f"{name}: expected an int, got {type(value).__name__}")
    if value < minimum:
        raise ValueError(f"{name}: expected an int ≥ {minimum}, got {value}")
    return int(value)


def checked_number(
    value: object,
    name: str,
    *,
    low: float = 0.0,
    high: float = math.inf,
    low_inclusive: bool = False,
) -> float:
    """``value`` as a finite ``float`` in ``(low, high]`` (``[low, high]`` if ``low_inclusive``)."""
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise TypeError(f"{name}: expected a float, got {type(value).__name__}")
    above = value >= low if low_inclusive else value > low
    if not (math.isfinite(value) and above and value <= high):
        if math.isinf(high):
            wanted = f"a finite value {'≥' if low_inclusive else '>'} {low:g}"
        else:
            wanted = f"a value in {'[' if low_inclusive else '('}{low:g}, {high:g}]"
        raise ValueError(f"{name}: expected {wanted}, got {value}")
    return float(value)
