"""Keypoint input (``+video.features=keypoints``): the models read detector-like 2D keypoints
instead of the backbone's image features.

Each frame's input is the 42-vector of its common-14 keypoints, crop-normalised, in joint order
``[x, y, c]`` (:func:`keypoint_vector`); a joint with confidence 0 (not detected) has x = y = 0,
OpenPose's convention for a missing joint, so its position never leaks in. What the detector
saw:

- the simulated benchmark's **2D-only** sequences already carry detector-like labels (noise,
  random confidence, 0 where occluded): used as they are;
- its **3D** sequences carry the true keypoints (confidence 1): a seeded simulated detector is
  applied to them (:func:`detected_keypoints`: Gaussian noise of :data:`DETECTOR_NOISE` in crop
  units — the benchmark's ``noise.detector`` — a confidence drawn from
  :data:`DETECTOR_CONFIDENCE`, and 0 on occluded joints), seeded by ``video.seed`` and the
  sequence's name, so a run is reproducible and training, validation and test differ;
- VIBE-format databases' ``joints2D`` (detections or labels) are used as they are.

The labels (``kp2d``) of every sequence are unchanged; only ``features`` is replaced.
"""

from __future__ import annotations

import dataclasses
import zlib
from collections.abc import Mapping

import numpy as np

from meva.video.dataset import NUM_KEYPOINTS, VideoDatasetPart, VideoSequence

__all__ = [
    "DETECTOR_CONFIDENCE",
    "DETECTOR_NOISE",
    "FEATURE_KINDS",
    "KEYPOINT_FEATURE_DIM",
    "detected_keypoints",
    "keypoint_parts",
    "keypoint_vector",
]

FEATURE_KINDS = ("backbone", "keypoints")
KEYPOINT_FEATURE_DIM = NUM_KEYPOINTS * 3
DETECTOR_NOISE = 0.02  # crop units (the benchmark's noise.detector)
DETECTOR_CONFIDENCE = (0.6, 1.0)  # the benchmark's detector confidences


def keypoint_vector(keypoints: np.ndarray) -> np.ndarray:
    """Keypoints (T, 14, 3) crop-normalised + confidence → model input (T, 42) float32."""
    kp = np.asarray(keypoints, dtype=np.float32)
    if kp.ndim != 3 or kp.shape[1:] != (NUM_KEYPOINTS, 3):
        raise ValueError(f"keypoints: expected (T, 14, 3) crop-normalised + confidence, got "
                         f"{kp.shape}")  # fmt: skip
    out = kp.copy()
    out[out[..., 2] <= 0] = 0.0
    return out.reshape(len(kp), KEYPOINT_FEATURE_DIM)


def detected_keypoints(seq: VideoSequence, seed: int) -> np.ndarray:
    """What a simulated detector reports for a sequence with true keypoints (module docstring)."""
    rng = np.random.default_rng([seed, zlib.crc32(f"{seq.dataset}/{seq.name}".encode())])
    kp = np.asarray(seq.kp2d, dtype=np.float64)
    xy = kp[..., :2] + DETECTOR_NOISE * rng.standard_normal(kp[..., :2].shape)
    conf = rng.uniform(*DETECTOR_CONFIDENCE, size=kp.shape[:2])
    if seq.occluded is not None:
        conf = np.where(np.asarray(seq.occluded, dtype=bool), 0.0, conf)
    return np.concatenate([xy, conf[..., None]], axis=-1).astype(np.float32)


def _input_keypoints(seq: VideoSequence, seed: int) -> np.ndarray:
    true_labels = seq.has_3d and bool(np.all(np.asarray(seq.kp2d)[..., 2] == 1.0))
    return detected_keypoints(seq, seed) if true_labels else np.asarray(seq.kp2d)


def keypoint_parts(parts: Mapping[str, VideoDatasetPart], seed: int) -> dict[str, VideoDatasetPart]:
    """``parts`` with every sequence's ``features`` replaced by its keypoint vectors."""
    return {
        name: dataclasses.replace(part, sequences=[
            dataclasses.replace(s, features=keypoint_vector(_input_keypoints(s, seed)))
            for s in part.sequences
        ])
        for name, part in parts.items()
    }  # fmt: skip
