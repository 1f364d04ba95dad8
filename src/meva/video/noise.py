"""Temporally correlated evidence noise for the simulated benchmark: a stationary AR(1) process.

The discrete Ornstein–Uhlenbeck process of amplitude σ and correlation time τ (frames), drawn
independently for every element of a per-frame array:

    x_0 = σ·ε_0,   x_t = ρ·x_{t−1} + σ·√(1 − ρ²)·ε_t,   ρ = exp(−1/τ),   ε_t ~ N(0, 1),

so that, at every frame, Var(x_t) = σ² and the lag-k autocorrelation is corr(x_t, x_{t+k}) =
ρ^k = exp(−k/τ). It stands for the errors of a real frame-wise model that persist for many frames
(a wrong depth, a bad crop), beside the white per-frame part (docs/video.md).
"""

from __future__ import annotations

import numpy as np

__all__ = ["ar1_coefficient", "correlated_noise"]


def ar1_coefficient(frames: float) -> float:
    """ρ = exp(−1/τ) of an AR(1) process with correlation time ``frames`` = τ > 0."""
    if not frames > 0:
        raise ValueError(f"frames: expected a correlation time > 0 frames, got {frames}")
    return float(np.exp(-1.0 / frames))


def correlated_noise(
    rng: np.random.Generator, shape: tuple[int, ...], amplitude: float, frames: float
) -> np.ndarray:
    """A stationary AR(1) draw of ``shape`` = (T, ...) float64, time along axis 0.

    ``amplitude`` σ is the per-element std, ``frames`` τ the correlation time (see the module
    docstring). Draws exactly ``prod(shape)`` standard normals from ``rng``, in one call.
    """
    if amplitude < 0:
        raise ValueError(f"amplitude: expected a std ≥ 0, got {amplitude}")
    rho = ar1_coefficient(frames)
    eps = rng.standard_normal(shape)
    out = np.empty(shape, dtype=np.float64)
    out[0] = eps[0]
    innovation = np.sqrt(1.0 - rho * rho)
    for t in range(1, shape[0]):
        out[t] = rho * out[t - 1] + innovation * eps[t]
    return amplitude * out
