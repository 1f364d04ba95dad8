"""A 2D detector's errors, measured on real detectors (issue #31, point 1).

What a keypoint model meets on real video is not the benchmark's detector (white noise of 0.02
crop units, confidences uniform in [0.6, 1]) but a real one. :class:`DetectorErrorModel` samples
what a real detector reports for true common-14 keypoints, and every number of
:data:`REAL_DETECTOR` says where it comes from. Units: errors are fractions of the **box side**
(the square crop box, 1.2 × the keypoints' extent, VIBE's); a crop-normalised coordinate
(:func:`meva.video.camera.normalize_to_crop`, side = 2 units) moves by twice that. Times are in
seconds, so one model serves every frame rate.

The error of joint j in frame t, per image axis, is the sum of three independent parts:

- a **bias** b_j, constant over a sequence (per-axis std ``bias``): where this detector puts the
  joint on this person, against where the body's joint is;
- a **fluctuation** c_{t,j}, a stationary AR(1) process (:func:`meva.video.noise.correlated_noise`)
  of std ``spread[j]`` and correlation time ``correlation_seconds``: errors that persist for a
  few frames (a sleeve, motion blur, a limb in front of another);
- a **jitter** w_{t,j}, white (std ``white``): the frame-to-frame scatter.

Besides: a **confidence** per joint and frame, drawn from the joint's measured distribution
(``confidence_quantiles``, inverse-CDF sampling) through a Gaussian copula with the same
correlation time, so a joint stays unsure for a while; **dropouts**, runs of frames in which a
joint is not detected (confidence 0; a two-state Markov chain with stationary share
``dropout_fraction`` and mean run ``dropout_seconds``); **left/right swaps** of a pair's two
detections, runs of frames covering ``swap_fraction`` of a pair's frames, ``swap_seconds`` long
on average; and **definitional offsets** (:func:`detector_joints_3d`): a
detector's hips are not the body's hip joints, its neck is the shoulders' midpoint.

Where the numbers come from (:data:`REAL_DETECTOR`):

- **The per-joint profile** of ``spread``: COCO's per-keypoint OKS sigmas (:data:`COCO_SIGMAS`,
  ``pycocotools`` ``COCOeval.Params.kpt_oks_sigmas``; Ronchi & Perona, "Benchmarking and Error
  Diagnosis in Multi-Instance Pose Estimation", ICCV 2017): σ_i² = E[d_i² / s²], the annotators'
  spread of keypoint i in units of the object scale s (wrists 0.062, hips 0.107, ankles 0.089).
  Common-14's neck is the shoulders' midpoint (σ / √2 of a shoulder's); COCO has no head top, so
  its value is the clip's (below) relative to the other joints'.
- **The level** of ``spread`` and the ``bias``: the real Pose2Sim clip (``cam03``, 100 frames,
  60 fps, 1088 × 1920), MediaPipe's track (:mod:`meva.video.video_detector`) against OpenPose
  BODY_25B's (:mod:`meva.video.openpose`) on the same frames: the median over joints of the
  per-axis robust std of their difference, /√2 (two independent detectors of equal error), sets
  the median of ``spread``; the std over joints and axes of the difference's per-joint mean, /√2,
  is ``bias``. The median distance between the two is 0.018 of the box (docs/predict.md).
- ``correlation_seconds``: the lag at which the autocorrelation of that difference falls to 1/e
  (averaged over joints detected in every frame).
- ``white``: OpenPose's jitter on the clip, the robust std of x_t − (x_{t−1} + x_{t+1}) / 2 over
  √1.5 (MediaPipe smooths over time, so its jitter is far smaller).
- ``confidence_quantiles``: OpenPose's confidences per joint on the clip (OpenPose is what most
  users bring; MediaPipe's visibility is near 1 where it is above its 0.5 threshold).
- ``dropout_fraction`` / ``dropout_seconds``: MediaPipe on the clip (OpenPose detected every
  joint in every frame): 3 of the 14 joints (the far side's knee, elbow, wrist) were lost for
  35–44 % of the frames in runs of 11–27 frames; over all joints that is the fraction given.
- ``swap_fraction``: neither track swaps a pair once (a swap: exchanging a pair's two detections
  fits the neighbouring frames better), so the rate is the 95 % upper bound of zero events in the
  pair-frames looked at (3 / n, the rule of three).
- ``hip_lateral_m``: on both tracks the hips are 0.126 of the head-top-to-ankle height apart,
  the built-in body's hip joints 0.086 (the shoulders agree: 0.22 against 0.21): the detectors
  mark the hips on the pelvis' outline, not at the joint centres. Each hip moves outwards by half
  the difference, scaled by the built-in body's 1.635 m head top to ankle.
- ``head_top_m``: 0 by default. Both detectors put the head top 0.27 of that height above the
  shoulders' midpoint, the built-in body 0.20; one performer from one view cannot tell a
  definitional offset from his proportions or the camera's elevation, so it is not applied (the
  measured value is :data:`MEASURED_HEAD_TOP_M`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy.special import ndtr

from meva.geometry.joints import COMMON14_MIRROR, COMMON14_NAMES
from meva.video.noise import correlated_noise

__all__ = [
    "CLIP_CONFIDENCE_QUANTILES",
    "COCO_SIGMAS",
    "LR_PAIRS",
    "MEASURED_HEAD_TOP_M",
    "REAL_DETECTOR",
    "Detections",
    "DetectorErrorModel",
    "coco_spread_profile",
    "detector_joints_3d",
    "measure_disagreement",
    "measure_track",
]

# COCO's keypoint OKS sigmas (pycocotools COCOeval.Params.kpt_oks_sigmas, the 17 COCO keypoints).
COCO_SIGMAS: dict[str, float] = {
    "nose": 0.026, "eye": 0.025, "ear": 0.035, "shoulder": 0.079, "elbow": 0.072,
    "wrist": 0.062, "hip": 0.107, "knee": 0.087, "ankle": 0.089,
}  # fmt: skip
# Common-14 pairs (right index first): ankles, knees, hips, wrists, elbows, shoulders.
LR_PAIRS: tuple[tuple[int, int], ...] = tuple((i, COMMON14_MIRROR[i]) for i in (0, 1, 2, 6, 7, 8))
_NECK, _HEADTOP = COMMON14_NAMES.index("neck"), COMMON14_NAMES.index("headtop")
_RHIP, _LHIP = COMMON14_NAMES.index("rhip"), COMMON14_NAMES.index("lhip")
_RSHOULDER, _LSHOULDER = COMMON14_NAMES.index("rshoulder"), COMMON14_NAMES.index("lshoulder")
# The built-in body at β = 0: head top to ankle, metres (meva.geometry.builtin_body).
_BUILTIN_HEIGHT_M = 1.635
# Measured on the Pose2Sim clip (module docstring): hip width and head top above the shoulders'
# midpoint, as fractions of the head-top-to-ankle height, the detectors' and the built-in body's.
_DETECTOR_HIP_WIDTH, _BODY_HIP_WIDTH = 0.126, 0.086
_DETECTOR_HEAD_ABOVE_SHOULDERS, _BODY_HEAD_ABOVE_SHOULDERS = 0.27, 0.199
MEASURED_HEAD_TOP_M = (
    _DETECTOR_HEAD_ABOVE_SHOULDERS - _BODY_HEAD_ABOVE_SHOULDERS
) * _BUILTIN_HEIGHT_M


def coco_spread_profile() -> np.ndarray:
    """COCO's per-keypoint sigmas on common-14 (14,), the head top NaN (COCO has none); the neck,
    the shoulders' midpoint, has a shoulder's sigma / √2."""
    out = np.full(len(COMMON14_NAMES), np.nan)
    for j, name in enumerate(COMMON14_NAMES):
        part = name[1:] if name[0] in "rl" and name[1:] in COCO_SIGMAS else None
        if part is not None:
            out[j] = COCO_SIGMAS[part]
    out[_NECK] = COCO_SIGMAS["shoulder"] / math.sqrt(2.0)
    return out


@dataclass(frozen=True)
class Detections:
    """What the detector reports: ``keypoints`` (T, 14, 3) ``x, y, confidence`` in the input's
    units (confidence 0: not detected), ``dropped`` (T, 14) and ``swapped`` (T, 6) (per
    :data:`LR_PAIRS`) booleans, ``error`` (T, 14, 2) the positional error added (before swaps)."""

    keypoints: np.ndarray
    dropped: np.ndarray
    swapped: np.ndarray
    error: np.ndarray


@dataclass(frozen=True)
class DetectorErrorModel:
    """A real detector's errors on common-14 (module docstring): ``spread`` (14,), ``white`` and
    ``bias`` per-axis stds in box sides; ``correlation_seconds`` of the fluctuation and the
    confidence; ``confidence_quantiles`` (14, Q) each joint's confidence at the evenly spaced
    probabilities 0, 1/(Q−1), …, 1; dropout and swap runs; the definitional offsets in metres."""

    spread: tuple[float, ...]
    white: float
    bias: float
    correlation_seconds: float
    confidence_quantiles: tuple[tuple[float, ...], ...]
    dropout_fraction: float
    dropout_seconds: float
    swap_fraction: float
    swap_seconds: float
    hip_lateral_m: float
    head_top_m: float = 0.0
    origin: str = field(default="", compare=False)

    def __post_init__(self) -> None:
        spread = np.asarray(self.spread, dtype=float)
        quantiles = np.asarray(self.confidence_quantiles, dtype=float)
        if spread.shape != (len(COMMON14_NAMES),) or not np.all(spread >= 0):
            raise ValueError(f"spread: expected 14 stds >= 0 (box sides), got {self.spread}")
        for name in ("white", "bias", "hip_lateral_m", "head_top_m"):
            if not math.isfinite(getattr(self, name)) or (name in ("white", "bias") and
                                                          getattr(self, name) < 0):  # fmt: skip
                raise ValueError(f"{name}: expected a finite value (stds >= 0), got "
                                 f"{getattr(self, name)}")  # fmt: skip
        for name in ("correlation_seconds", "dropout_seconds", "swap_seconds"):
            if not getattr(self, name) > 0:
                raise ValueError(f"{name}: expected a duration > 0 s, got {getattr(self, name)}")
        if quantiles.ndim != 2 or quantiles.shape[0] != len(COMMON14_NAMES) or \
                quantiles.shape[1] < 2:  # fmt: skip
            raise ValueError("confidence_quantiles: expected 14 rows of >= 2 quantiles, got "
                             f"shape {quantiles.shape}")  # fmt: skip
        if np.any(np.diff(quantiles, axis=1) < 0) or quantiles.min() <= 0 or quantiles.max() > 1:
            raise ValueError("confidence_quantiles: expected each row increasing, in (0, 1]")
        if not 0 <= self.dropout_fraction < 1 or not 0 <= self.swap_fraction < 1:
            raise ValueError(f"dropout_fraction, swap_fraction: expected probabilities in [0, 1), "
                             f"got {self.dropout_fraction}, {self.swap_fraction}")  # fmt: skip

    def detect(self, keypoints: np.ndarray, fps: float, rng: np.random.Generator,
               unit: float | np.ndarray = 2.0) -> Detections:  # fmt: skip
        """Sample what the detector reports for true keypoints (T, 14, 2) (or (T, 14, 3), the
        third channel ignored) filmed at ``fps``; ``unit`` is the box side in the keypoints'
        units, one or per frame (T,): 2 for crop-normalised coordinates, the side in pixels for
        pixels."""
        kp = np.asarray(keypoints, dtype=np.float64)
        if kp.ndim != 3 or kp.shape[1] != len(COMMON14_NAMES) or kp.shape[2] not in (2, 3):
            raise ValueError(f"keypoints: expected (T, 14, 2 or 3), got {kp.shape}")
        frames, joints = kp.shape[:2]
        side = np.broadcast_to(np.asarray(unit, dtype=np.float64), (frames,))
        if not fps > 0 or not np.all(side > 0):
            raise ValueError(f"fps, unit: expected > 0, got {fps}, {unit}")
        tau = self.correlation_seconds * fps
        spread = np.asarray(self.spread)[None, :, None]
        error = self.bias * rng.standard_normal((1, joints, 2))
        error = error + spread * correlated_noise(rng, (frames, joints, 2), 1.0, tau)
        error = error + self.white * rng.standard_normal((frames, joints, 2))
        error = error * side[:, None, None]
        confidence = self._confidence(correlated_noise(rng, (frames, joints), 1.0, tau))
        dropped = _runs(rng, (frames, joints), self.dropout_fraction, self.dropout_seconds * fps)
        swapped = _runs(rng, (frames, len(LR_PAIRS)), self.swap_fraction,
                        self.swap_seconds * fps)  # fmt: skip
        xy = kp[..., :2] + error
        out = np.concatenate([xy, confidence[..., None]], axis=-1)
        for p, (right, left) in enumerate(LR_PAIRS):
            rows = swapped[:, p]
            out[rows, right], out[rows, left] = out[rows, left].copy(), out[rows, right].copy()
        out[dropped, 2] = 0.0
        return Detections(out, dropped, swapped, error)

    def _confidence(self, z: np.ndarray) -> np.ndarray:
        """Standard normals (T, 14) → confidences by each joint's quantile function."""
        quantiles = np.asarray(self.confidence_quantiles)
        probs = np.linspace(0.0, 1.0, quantiles.shape[1])
        u = ndtr(z)
        return np.stack([np.interp(u[:, j], probs, quantiles[j]) for j in range(z.shape[1])],
                        axis=1)  # fmt: skip


def _runs(rng: np.random.Generator, shape: tuple[int, int], share: float,
          mean_frames: float) -> np.ndarray:  # fmt: skip
    """(T, N) booleans from N independent stationary two-state Markov chains whose True runs
    last ``mean_frames`` on average (at least 1) and cover ``share`` of the frames."""
    frames = shape[0]
    if share <= 0:
        return np.zeros(shape, dtype=bool)
    leave = 1.0 / max(mean_frames, 1.0)  # P(on → off)
    enter = min(1.0, leave * share / (1.0 - share))  # P(off → on): stationary share = share
    u = rng.random(shape)
    out = np.empty(shape, dtype=bool)
    out[0] = u[0] < share
    for t in range(1, frames):
        out[t] = np.where(out[t - 1], u[t] >= leave, u[t] < enter)
    return out


def detector_joints_3d(joints: np.ndarray, model: DetectorErrorModel) -> np.ndarray:
    """The body's common-14 joints (..., 14, 3), metres → where the detector's joints are: the
    hips ``hip_lateral_m`` further out along the line through them, the neck the shoulders'
    midpoint, the head top ``head_top_m`` further along the neck → head top direction."""
    out = np.array(joints, dtype=np.float64, copy=True)
    if out.shape[-2:] != (len(COMMON14_NAMES), 3):
        raise ValueError(f"joints: expected (..., 14, 3) metres, got {out.shape}")
    across = out[..., _LHIP, :] - out[..., _RHIP, :]
    across /= np.maximum(np.linalg.norm(across, axis=-1, keepdims=True), 1e-9)
    out[..., _LHIP, :] += model.hip_lateral_m * across
    out[..., _RHIP, :] -= model.hip_lateral_m * across
    out[..., _NECK, :] = (out[..., _LSHOULDER, :] + out[..., _RSHOULDER, :]) / 2
    up = out[..., _HEADTOP, :] - out[..., _NECK, :]
    up /= np.maximum(np.linalg.norm(up, axis=-1, keepdims=True), 1e-9)
    out[..., _HEADTOP, :] += model.head_top_m * up
    return out


# ---- measuring a real track -------------------------------------------------------------------


def _robust_std(x: np.ndarray, axis: int | tuple[int, ...] | None = None) -> np.ndarray:
    """1.4826 × the median absolute deviation from the median: a Gaussian's std, robust."""
    med = np.median(x, axis=axis, keepdims=True)
    return 1.4826 * np.median(np.abs(x - med), axis=axis)


def _count_swaps(xy: np.ndarray, seen: np.ndarray) -> tuple[int, int]:
    """(swaps, pair-frames looked at): frames t (with t ± 1) where a pair exchanged fits the
    neighbours' midpoints better than as detected, both joints seen in all three frames."""
    swaps = looked = 0
    mid = (xy[:-2] + xy[2:]) / 2
    for right, left in LR_PAIRS:
        ok = seen[:-2, [right, left]].all(1) & seen[1:-1, [right, left]].all(1) & \
            seen[2:, [right, left]].all(1)  # fmt: skip
        keep = (np.linalg.norm(xy[1:-1, right] - mid[:, right], axis=-1)
                + np.linalg.norm(xy[1:-1, left] - mid[:, left], axis=-1))  # fmt: skip
        cross = (np.linalg.norm(xy[1:-1, left] - mid[:, right], axis=-1)
                 + np.linalg.norm(xy[1:-1, right] - mid[:, left], axis=-1))  # fmt: skip
        swaps += int(np.sum(ok & (cross < keep)))
        looked += int(np.sum(ok))
    return swaps, looked


def measure_track(keypoints: np.ndarray, box_side: np.ndarray, quantiles: int = 11) -> dict:
    """One detector's track (T, 14, 3) pixels + confidence and its box sides (T,) pixels →
    ``white`` (its jitter, box sides), ``confidence_quantiles`` (14, ``quantiles``) of the
    detected joints' confidences, ``dropout_fraction`` and ``dropout_runs`` (the lengths of the
    runs of undetected frames), ``swaps`` and ``swap_pair_frames`` (:func:`_count_swaps`)."""
    kp = np.asarray(keypoints, dtype=np.float64)
    side = np.asarray(box_side, dtype=np.float64)
    seen = kp[..., 2] > 0
    xy = kp[..., :2] / side[:, None, None]
    both = seen[:-2] & seen[1:-1] & seen[2:]
    residual = xy[1:-1] - (xy[:-2] + xy[2:]) / 2
    white = float(_robust_std(residual[both].reshape(-1)) / math.sqrt(1.5))
    probs = np.linspace(0, 1, quantiles)
    conf = np.stack([np.quantile(kp[seen[:, j], j, 2], probs) if seen[:, j].any()
                     else np.full(quantiles, np.nan) for j in range(kp.shape[1])])  # fmt: skip
    runs = []
    for j in range(kp.shape[1]):
        length = 0
        for lost in ~seen[:, j]:
            if lost:
                length += 1
            elif length:
                runs.append(length)
                length = 0
        if length:
            runs.append(length)
    swaps, looked = _count_swaps(xy, seen)
    return {"white": white, "confidence_quantiles": conf,
            "dropout_fraction": float(np.mean(~seen)), "dropout_runs": runs, "swaps": swaps,
            "swap_pair_frames": looked}  # fmt: skip


def measure_disagreement(first: np.ndarray, second: np.ndarray, box_side: np.ndarray,
                         fps: float) -> dict:  # fmt: skip
    """Two detectors' tracks (T, 14, 3) of the same frames, pixels + confidence, and the box
    sides (T,) → per joint the per-axis robust std of their difference over √2 (``spread``, box
    sides, NaN where fewer than 10 frames have both), the std over joints and axes of its
    per-joint mean over √2 (``bias``), ``correlation_seconds`` (where its autocorrelation,
    averaged over the joints both detect in every frame, falls to 1/e) and the ``median_distance``
    (box sides)."""
    a, b = np.asarray(first, dtype=np.float64), np.asarray(second, dtype=np.float64)
    side = np.asarray(box_side, dtype=np.float64)[:, None, None]
    both = (a[..., 2] > 0) & (b[..., 2] > 0)
    diff = (a[..., :2] - b[..., :2]) / side
    spread = np.full(a.shape[1], np.nan)
    means = []
    for j in range(a.shape[1]):
        if both[:, j].sum() >= 10:
            d = diff[both[:, j], j]
            spread[j] = float(np.mean(_robust_std(d, axis=0))) / math.sqrt(2.0)
            means.append(d.mean(0))
    complete = [j for j in range(a.shape[1]) if both[:, j].all()]
    curves = []
    for j in complete:
        y = diff[:, j] - diff[:, j].mean(0)
        energy = (y * y).sum()
        curves.append([(y[:-k] * y[k:]).sum() / energy if k else 1.0 for k in range(len(y) // 2)])
    curve = np.mean(curves, axis=0)
    below = np.nonzero(curve < math.exp(-1.0))[0]
    if len(below) == 0:
        raise ValueError("measure_disagreement: the autocorrelation never falls to 1/e")
    k = int(below[0])
    lag = k - 1 + (curve[k - 1] - math.exp(-1.0)) / (curve[k - 1] - curve[k])  # linear between
    dist = np.linalg.norm(diff, axis=-1)[both]
    return {
        "spread": spread,
        "bias": float(np.std(np.asarray(means)) / math.sqrt(2.0)),
        "correlation_seconds": float(lag / fps),
        "median_distance": float(np.median(dist)),
    }


# ---- the measured model -----------------------------------------------------------------------

# The Pose2Sim clip's measures (module docstring; tests/benchmarks/detector_error_stats.py
# prints them, tests/video/test_detector_errors.py re-measures the OpenPose ones): box sides.
CLIP_SPREAD_MEDIAN = 0.00604  # median over the 13 joints besides the head top
CLIP_HEADTOP_RATIO = 2.58  # the head top's spread / that median
CLIP_BIAS = 0.00755
CLIP_WHITE = 0.00371  # OpenPose's jitter
CLIP_CORRELATION_SECONDS = 0.156
CLIP_DROPOUT_FRACTION = 0.0871  # MediaPipe: 122 of 1400 joint-frames
CLIP_DROPOUT_SECONDS = 0.339  # MediaPipe: runs of 24, 11, 27, 17, 24, 19 frames at 60 fps
CLIP_SWAP_PAIR_FRAMES = 1050  # OpenPose 588 + MediaPipe 462, no swap in either
# OpenPose BODY_25B's confidences on the clip, per common-14 joint, at probabilities 0, 0.1, …, 1.
CLIP_CONFIDENCE_QUANTILES: tuple[tuple[float, ...], ...] = (
    (0.323, 0.421, 0.466, 0.550, 0.607, 0.640, 0.663, 0.676, 0.703, 0.745, 0.807),
    (0.328, 0.381, 0.420, 0.481, 0.579, 0.601, 0.645, 0.682, 0.707, 0.763, 0.852),
    (0.465, 0.580, 0.599, 0.609, 0.619, 0.625, 0.630, 0.635, 0.647, 0.733, 0.849),
    (0.500, 0.571, 0.599, 0.615, 0.620, 0.628, 0.634, 0.640, 0.653, 0.718, 0.793),
    (0.517, 0.609, 0.626, 0.639, 0.644, 0.654, 0.667, 0.678, 0.689, 0.742, 0.825),
    (0.499, 0.613, 0.636, 0.646, 0.655, 0.660, 0.666, 0.674, 0.694, 0.719, 0.771),
    (0.061, 0.225, 0.299, 0.392, 0.417, 0.426, 0.441, 0.455, 0.503, 0.616, 0.671),
    (0.348, 0.413, 0.430, 0.460, 0.500, 0.537, 0.590, 0.619, 0.632, 0.695, 0.751),
    (0.476, 0.586, 0.608, 0.618, 0.632, 0.654, 0.663, 0.672, 0.679, 0.729, 0.824),
    (0.533, 0.604, 0.613, 0.628, 0.638, 0.650, 0.668, 0.674, 0.688, 0.728, 0.823),
    (0.374, 0.585, 0.610, 0.627, 0.638, 0.658, 0.671, 0.686, 0.705, 0.735, 0.824),
    (0.348, 0.527, 0.656, 0.668, 0.677, 0.685, 0.689, 0.695, 0.709, 0.740, 0.788),
    (0.476, 0.586, 0.607, 0.616, 0.627, 0.634, 0.651, 0.662, 0.674, 0.728, 0.821),
    (0.239, 0.449, 0.513, 0.547, 0.573, 0.606, 0.623, 0.630, 0.638, 0.649, 0.689),
)  # fmt: skip


def _real_spread() -> tuple[float, ...]:
    """COCO's profile scaled to the clip's median; the head top the clip's ratio of it."""
    coco = coco_spread_profile()
    spread = coco * (CLIP_SPREAD_MEDIAN / np.median(coco[:_HEADTOP]))
    spread[_HEADTOP] = CLIP_HEADTOP_RATIO * CLIP_SPREAD_MEDIAN
    return tuple(round(float(s), 5) for s in spread)


REAL_DETECTOR = DetectorErrorModel(
    spread=_real_spread(),
    white=CLIP_WHITE,
    bias=CLIP_BIAS,
    correlation_seconds=CLIP_CORRELATION_SECONDS,
    confidence_quantiles=CLIP_CONFIDENCE_QUANTILES,
    dropout_fraction=CLIP_DROPOUT_FRACTION,
    dropout_seconds=CLIP_DROPOUT_SECONDS,
    swap_fraction=round(3.0 / CLIP_SWAP_PAIR_FRAMES, 5),  # the rule of three: 0 of 1050
    swap_seconds=0.1,  # none seen: a swap is assumed to last a few frames
    hip_lateral_m=round((_DETECTOR_HIP_WIDTH - _BODY_HIP_WIDTH) / 2 * _BUILTIN_HEIGHT_M, 4),
    origin="the Pose2Sim clip (OpenPose BODY_25B and MediaPipe, cam03) and COCO's OKS sigmas",
)
