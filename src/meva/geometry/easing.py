"""Easing curves: the smooth 0 → 1 ramp that the built-in body (skinning weights fading across
a joint) and the motion generator (cross-fades, foot pitch) share."""

from __future__ import annotations

import numpy as np


def smoothstep(x: np.ndarray) -> np.ndarray:
    """3x² − 2x³ on [0, 1], clamped outside: a C¹ ramp from 0 to 1 (zero slope at both ends).

    Evaluated as ``x * x * (3 - 2x)``: the generated data's hashes depend on that order.
    """
    x = np.clip(x, 0.0, 1.0)
    return x * x * (3.0 - 2.0 * x)
