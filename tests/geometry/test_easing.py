"""The shared easing curve: ends, midpoint, clamping, zero slope at the ends."""

from __future__ import annotations

import numpy as np

from meva.geometry.easing import smoothstep


def test_smoothstep_ramps_from_0_to_1_with_flat_ends():
    x = np.array([-1.0, 0.0, 0.25, 0.5, 1.0, 2.0])
    np.testing.assert_array_equal(smoothstep(x), [0.0, 0.0, 0.15625, 0.5, 1.0, 1.0])
    h = 1e-6
    assert abs(smoothstep(np.array(h))) < 1e-10
    assert abs(1.0 - smoothstep(np.array(1.0 - h))) < 1e-10
    assert np.all(np.diff(smoothstep(np.linspace(0.0, 1.0, 101))) > 0)
