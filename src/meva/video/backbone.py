"""The frozen backbone of the simulated benchmark: a fixed, seeded random network.

It stands in for SPIN's ResNet-50 (MEVA_REFERENCE §3.1): per frame it maps the *evidence* a
photograph would carry — the camera-frame body pose as 6D rotations (24 × 6, the column layout of
:mod:`meva.geometry.rotations`), the crop-normalised 2D keypoints (J × 2) and the sequence's
appearance code (who is filmed, their clothes, the lighting) — to a D-dimensional feature vector.

All inputs enter the first layer before a tanh, so appearance changes the features in a
pose-dependent, non-additive way (an additive offset would be removed trivially by any temporal
model). The input blocks are scaled so their contributions to the first pre-activation have
standard deviation 1 (pose), ``keypoint_weight`` (keypoints) and ``appearance_strength``
(appearance). Weights come from ``numpy.random.default_rng(seed)``: same seed, same network,
bit-identical features. Computation is float32 numpy; the network has no trainable state.
"""

from __future__ import annotations

import numpy as np

__all__ = ["FrozenBackbone"]

POSE_DIM = 24 * 6
# Typical variance of a 6D entry (a unit column vector spreads its length over 3 entries).
_POSE_ENTRY_VARIANCE = 1.0 / 3.0
# Typical variance of a crop-normalised keypoint coordinate (a body fills about ±0.8 of the crop).
_KEYPOINT_ENTRY_VARIANCE = 0.1
_HIDDEN_GAIN = 1.5


class FrozenBackbone:
    """Fixed random tanh MLP: (pose 6D, keypoints, appearance) per frame → features (T, D).

    ``num_keypoints`` joints of 2D evidence, an ``appearance_dim`` code per sequence,
    ``num_layers`` hidden tanh layers of width ``hidden_dim`` and a linear read-out to
    ``feature_dim``. Features have roughly zero mean and standard deviation 0.5–0.7 per entry.
    """

    def __init__(
        self,
        feature_dim: int,
        num_keypoints: int,
        appearance_dim: int,
        hidden_dim: int,
        num_layers: int,
        keypoint_weight: float,
        appearance_strength: float,
        seed: int,
    ) -> None:
        for name, value in (
            ("feature_dim", feature_dim),
            ("num_keypoints", num_keypoints),
            ("hidden_dim", hidden_dim),
            ("num_layers", num_layers),
        ):
            if not isinstance(value, int | np.integer) or value < 1:
                raise ValueError(f"{name}: expected a positive integer, got {value!r}")
        if appearance_dim < 0 or keypoint_weight < 0 or appearance_strength < 0:
            raise ValueError(
                "appearance_dim, keypoint_weight, appearance_strength: expected ≥ 0, got "
                f"{appearance_dim}, {keypoint_weight}, {appearance_strength}"
            )
        self.feature_dim = int(feature_dim)
        self.num_keypoints = int(num_keypoints)
        self.appearance_dim = int(appearance_dim)
        rng = np.random.default_rng(seed)
        block_scale = np.concatenate(
            [
                np.full(POSE_DIM, 1.0 / np.sqrt(POSE_DIM * _POSE_ENTRY_VARIANCE)),
                np.full(
                    2 * num_keypoints,
                    keypoint_weight / np.sqrt(2 * num_keypoints * _KEYPOINT_ENTRY_VARIANCE),
                ),
                np.full(appearance_dim, appearance_strength / np.sqrt(max(appearance_dim, 1))),
            ]
        )
        in_dim = block_scale.shape[0]
        w_in = rng.standard_normal((in_dim, hidden_dim)) * block_scale[:, None]
        self._weights = [w_in.astype(np.float32)]
        self._biases = [(0.3 * rng.standard_normal(hidden_dim)).astype(np.float32)]
        for _ in range(num_layers - 1):
            w = rng.standard_normal((hidden_dim, hidden_dim)) * (_HIDDEN_GAIN / np.sqrt(hidden_dim))
            self._weights.append(w.astype(np.float32))
            self._biases.append((0.3 * rng.standard_normal(hidden_dim)).astype(np.float32))
        readout = rng.standard_normal((hidden_dim, feature_dim)) / np.sqrt(hidden_dim)
        self._readout = readout.astype(np.float32)

    def __call__(
        self, pose6d: np.ndarray, keypoints: np.ndarray, appearance: np.ndarray
    ) -> np.ndarray:
        """Features (T, D) float32 for ``pose6d`` (T, 144), ``keypoints`` (T, J, 2) crop-normalised
        and ``appearance`` (A,) for the whole sequence or (T, A) per frame."""
        pose6d = np.asarray(pose6d, dtype=np.float32)
        keypoints = np.asarray(keypoints, dtype=np.float32)
        appearance = np.asarray(appearance, dtype=np.float32)
        T = pose6d.shape[0]
        if pose6d.shape != (T, POSE_DIM):
            raise ValueError(f"pose6d: expected shape (T, {POSE_DIM}), got {pose6d.shape}")
        if keypoints.shape != (T, self.num_keypoints, 2):
            raise ValueError(
                f"keypoints: expected shape ({T}, {self.num_keypoints}, 2), got {keypoints.shape}"
            )
        if appearance.shape == (self.appearance_dim,):
            appearance = np.broadcast_to(appearance, (T, self.appearance_dim))
        if appearance.shape != (T, self.appearance_dim):
            raise ValueError(
                f"appearance: expected shape ({self.appearance_dim},) or "
                f"({T}, {self.appearance_dim}), got {appearance.shape}"
            )
        h = np.concatenate([pose6d, keypoints.reshape(T, -1), appearance], axis=1)
        for w, b in zip(self._weights, self._biases, strict=True):
            h = np.tanh(h @ w + b)
        return h @ self._readout
