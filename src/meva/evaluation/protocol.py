"""The evaluation protocol and the evaluation of a set of sequences under it.

A :class:`Protocol` names everything that makes two numbers comparable (joint set, pelvis,
Procrustes direction, windowing, valid mask, fps, units, post-filter) and prints it as a ``card``
that goes with every table. :func:`evaluate` computes the metrics of :mod:`meva.evaluation.metrics`
per sequence and aggregates them **frame-weighted**: positional metrics over all evaluated frames,
acceleration and velocity errors over all their kept terms (never across sequences, gaps in the
valid mask, or padding).

What :func:`evaluate` does not do: run a model or filter rotations. The windowing fields say how
the predictions were produced (:func:`meva.evaluation.windows.run_windowed` with ``window``,
``overlap``, ``seam``) and ``post_filter`` which rotation filter was applied before forward
kinematics (:meth:`Protocol.make_post_filter`); the evaluation stage does both and the card
records them.
"""

from __future__ import annotations

import logging
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field, fields
from types import MappingProxyType

import numpy as np
import torch

from meva.checks import checked_int
from meva.evaluation import metrics
from meva.evaluation.filters import FILTERS, RotationFilter, make_filter
from meva.evaluation.windows import SEAM_MODES, WindowPlan, plan_windows

__all__ = [
    "ACCEL_UNITS",
    "JOINT_SETS",
    "ORIGINAL_SCHEMES",
    "EvalResult",
    "EvalSequence",
    "Protocol",
    "evaluate",
]

log = logging.getLogger(__name__)

# Joint set name → number of joints.
JOINT_SETS: Mapping[str, int] = MappingProxyType({"common14": 14, "smpl24": 24, "h36m17": 17})
ACCEL_UNITS: tuple[str, ...] = ("mm/frame^2", "mm/s^2")
# scheme=<model> (eval=paper): each original code's own (overlap, seam) at the model's window —
# VIBE's evaluator: non-overlapping windows, complete ones only (MEVA_REFERENCE §5.4); MEVA's
# eval_meva.py: O = 10, cut mid-overlap (§5.1-5.2).
ORIGINAL_SCHEMES: Mapping[str, tuple[int, str]] = MappingProxyType(
    {"vibe": (0, "complete"), "meva": (10, "cut")}
)
ORIGINAL_NAMES: Mapping[str, str] = MappingProxyType({"vibe": "VIBE", "meva": "MEVA"})

ArrayLike = np.ndarray | torch.Tensor


@dataclass(frozen=True)
class Protocol:
    """How predictions are produced and scored; the defaults are the original code's evaluation.

    - ``joint_set``: ``common14`` | ``smpl24`` | ``h36m17`` (checks J of every sequence).
    - ``pelvis``: root subtracted before MPJPE and the acceleration/velocity metrics:
      ``hips_midpoint`` (joints 2, 3 of common-14), a joint index (0 is the pelvis of SMPL-24 and
      H36M-17), or ``none``.
    - ``window``, ``overlap``, ``seam``: long-sequence inference (:mod:`meva.evaluation.windows`).
    - ``stride``: when given, every model runs over windows ``stride`` frames apart: the overlap
      is ``window − stride`` (``overlap`` must then be None) — ``eval=default`` (stride 8).
    - ``scheme``: ``explicit`` (the fields above) or a model name of :data:`ORIGINAL_SCHEMES`
      (``vibe``, ``meva``): that original code's own overlap and seam (``overlap``, ``seam`` and
      ``stride`` must then be None) — ``eval=paper``.
    - ``use_valid_mask``: exclude frames whose ``valid`` is False (and terms touching them).
    - ``fps``: frame rate of the sequences; ``accel_units``: ``mm/frame^2`` (the community
      convention) or ``mm/s^2`` (× fps²; velocity error then in mm/s, × fps).
    - ``post_filter`` and ``post_filter_params``: the rotation filter (:mod:`~.filters`).
    """

    joint_set: str = "common14"
    pelvis: str | int = "hips_midpoint"
    window: int = 90
    overlap: int | None = 10
    seam: str | None = "cut"
    stride: int | None = None
    scheme: str = "explicit"
    use_valid_mask: bool = True
    fps: float = 30.0
    accel_units: str = "mm/frame^2"
    post_filter: str = "none"
    post_filter_params: Mapping[str, float] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if self.joint_set not in JOINT_SETS:
            raise ValueError(
                f"joint_set: expected one of {sorted(JOINT_SETS)}, got {self.joint_set!r}"
            )
        self._check_pelvis()
        self._resolve_windows()
        if self.seam not in SEAM_MODES:
            raise ValueError(f"seam: expected one of {SEAM_MODES}, got {self.seam!r}")
        plan_windows(1, self.window, self.overlap, self.seam)  # validates window/overlap/seam
        if not isinstance(self.use_valid_mask, bool):
            raise TypeError(f"use_valid_mask: expected a bool, got {self.use_valid_mask!r}")
        if isinstance(self.fps, bool) or not isinstance(self.fps, int | float) or not self.fps > 0:
            raise ValueError(f"fps: expected a positive number, got {self.fps!r}")
        if self.accel_units not in ACCEL_UNITS:
            raise ValueError(
                f"accel_units: expected one of {ACCEL_UNITS}, got {self.accel_units!r}"
            )
        if self.post_filter not in FILTERS:
            raise ValueError(
                f"post_filter: expected one of {sorted(FILTERS)}, got {self.post_filter!r}"
            )
        object.__setattr__(
            self, "post_filter_params", MappingProxyType(dict(self.post_filter_params))
        )
        self.make_post_filter()  # validates the parameters

    def _resolve_windows(self) -> None:
        """Fill ``overlap`` and ``seam`` from ``scheme`` or ``stride``; refuse contradictions."""
        if self.scheme != "explicit":
            if self.scheme not in ORIGINAL_SCHEMES:
                raise ValueError(
                    f"scheme: expected 'explicit' or one of {sorted(ORIGINAL_SCHEMES)}, got "
                    f"{self.scheme!r}"
                )
            given = [k for k in ("overlap", "seam", "stride") if getattr(self, k) is not None]
            if given:
                raise ValueError(
                    f"scheme={self.scheme!r} fixes the overlap and seam of the original code: "
                    f"set {given} to null (or use scheme=explicit)"
                )
            overlap, seam = ORIGINAL_SCHEMES[self.scheme]
            object.__setattr__(self, "overlap", overlap)
            object.__setattr__(self, "seam", seam)
        elif self.stride is not None:
            stride = checked_int(self.stride, "stride", 1)
            if self.overlap is not None:
                raise ValueError(
                    f"stride={stride} sets the overlap to window − stride: set overlap to null, "
                    f"got overlap={self.overlap}"
                )
            if stride > self.window:
                raise ValueError(
                    f"stride: expected 1 ≤ stride ≤ window={self.window}, got {stride}"
                )
            object.__setattr__(self, "overlap", self.window - stride)
        elif self.overlap is None or self.seam is None:
            raise ValueError(
                "overlap and seam: required with scheme='explicit' and no stride, got "
                f"overlap={self.overlap!r}, seam={self.seam!r}"
            )

    def _check_pelvis(self) -> None:
        p = self.pelvis
        if isinstance(p, bool) or not isinstance(p, str | int):
            raise TypeError(f"pelvis: expected 'hips_midpoint', 'none' or an int, got {p!r}")
        if isinstance(p, str) and p not in ("hips_midpoint", "none"):
            raise ValueError(f"pelvis: expected 'hips_midpoint', 'none' or an int, got {p!r}")
        if p == "hips_midpoint" and self.joint_set != "common14":
            raise ValueError(
                f"pelvis='hips_midpoint' is defined for joint_set='common14' only, got "
                f"{self.joint_set!r}; use a joint index (0 for smpl24/h36m17)"
            )
        if isinstance(p, int) and not 0 <= p < JOINT_SETS[self.joint_set]:
            raise ValueError(f"pelvis: joint index {p} out of range for {self.joint_set}")

    @classmethod
    def from_mapping(cls, config: Mapping[str, object]) -> Protocol:
        """Build from a mapping such as the Hydra group ``eval`` (unknown keys are an error)."""
        known = {f.name for f in fields(cls)}
        unknown = sorted(set(config) - known)
        if unknown:
            raise ValueError(
                f"eval config: unknown key(s) {unknown}; expected keys {sorted(known)}"
            )
        values = dict(config)
        if "post_filter_params" in values and values["post_filter_params"] is not None:
            values["post_filter_params"] = dict(values["post_filter_params"])
        elif "post_filter_params" in values:
            values["post_filter_params"] = {}
        return cls(**values)

    @property
    def num_joints(self) -> int:
        """J implied by ``joint_set``."""
        return JOINT_SETS[self.joint_set]

    @property
    def time_scale(self) -> float:
        """Factor from per-frame to the reported time unit: 1 (per frame) or fps (per second)."""
        return 1.0 if self.accel_units == "mm/frame^2" else float(self.fps)

    def make_post_filter(self) -> RotationFilter:
        """The rotation filter this protocol applies before forward kinematics."""
        return make_filter(self.post_filter, **dict(self.post_filter_params))

    def _windows_card(self) -> str:
        if self.seam == "none":
            windows = f"windows W={self.window} non-overlapping (end-aligned last)"
        elif self.seam == "complete":
            windows = (
                f"windows W={self.window} non-overlapping, complete windows only (tail unscored)"
            )
        elif self.stride is not None:
            windows = (
                f"windows W={self.window} stride {self.stride} (O={self.overlap}) seam={self.seam}"
            )
        else:
            windows = f"windows W={self.window} O={self.overlap} seam={self.seam}"
        if self.scheme != "explicit":
            windows = f"{ORIGINAL_NAMES[self.scheme]}'s own scheme: {windows}"
        return windows

    def plan(self, num_frames: int) -> WindowPlan:
        """The windows of an ``num_frames`` sequence under this protocol."""
        return plan_windows(num_frames, self.window, self.overlap, self.seam)

    def scored_frames(self, num_frames: int) -> int:
        """How many leading frames of a sequence get a prediction: all, except under
        ``complete`` (VIBE's evaluator), the whole windows only (0 below one window)."""
        if self.seam == "complete":
            return num_frames - num_frames % self.window
        return num_frames

    def seam_fraction(self, lengths: Iterable[int]) -> float:
        """The fraction of the acceleration terms of sequences of ``lengths`` frames (all their
        scored frames, no valid mask) that cross a window seam (:meth:`WindowPlan.seam_terms`)."""
        crossing = total = 0
        for n in lengths:
            n = self.scored_frames(n)
            if n >= 3:
                terms = self.plan(n).seam_terms()
                crossing += int(terms.sum())
                total += terms.size
        return crossing / total if total else float("nan")

    def card(self) -> str:
        """One line naming every choice that changes the numbers, for tables and logs."""
        if self.pelvis == "hips_midpoint":
            pelvis = "pelvis=mid(2,3)"
        elif self.pelvis == "none":
            pelvis = "no pelvis alignment"
        else:
            pelvis = f"pelvis=joint {self.pelvis}"
        windows = self._windows_card()
        params = ",".join(f"{k}={v}" for k, v in sorted(self.post_filter_params.items()))
        post = self.post_filter + (f"({params})" if params else "")
        vel = "mm/frame" if self.accel_units == "mm/frame^2" else "mm/s"
        return (
            f"joints={self.joint_set} | {pelvis} | PA: pred→gt similarity | {windows} | "
            f"valid mask={'on' if self.use_valid_mask else 'off'} | {self.fps:g} fps | "
            f"accel {self.accel_units}, vel {vel} | post-filter={post}"
        )


def _as_array(x: ArrayLike | None, name: str) -> np.ndarray | None:
    if x is None:
        return None
    if isinstance(x, torch.Tensor):
        return x.detach().cpu().numpy()
    if isinstance(x, np.ndarray):
        return x
    raise TypeError(f"{name}: expected a numpy array or torch tensor, got {type(x).__name__}")


@dataclass(frozen=True, eq=False)  # holds arrays: compare fields explicitly
class EvalSequence:
    """One evaluated sequence: joints (T, J, 3) in metres, optional vertices and valid mask (T,)."""

    name: str
    pred_joints: ArrayLike
    gt_joints: ArrayLike
    pred_verts: ArrayLike | None = None
    gt_verts: ArrayLike | None = None
    valid: ArrayLike | None = None

    def __post_init__(self) -> None:
        where = f"sequence {self.name!r}"
        pred = _as_array(self.pred_joints, f"{where}: pred_joints")
        gt = _as_array(self.gt_joints, f"{where}: gt_joints")
        if pred.ndim != 3 or pred.shape[-1] != 3 or pred.shape != gt.shape:
            raise ValueError(
                f"{where}: pred_joints and gt_joints must both be (T, J, 3), got "
                f"{pred.shape} and {gt.shape}"
            )
        if pred.shape[0] == 0:
            raise ValueError(f"{where}: has no frames")
        pv = _as_array(self.pred_verts, f"{where}: pred_verts")
        gv = _as_array(self.gt_verts, f"{where}: gt_verts")
        if (pv is None) != (gv is None):
            raise ValueError(f"{where}: give both pred_verts and gt_verts, or neither")
        if pv is not None and (
            pv.shape != gv.shape or pv.ndim != 3 or pv.shape[0] != pred.shape[0]
        ):
            raise ValueError(
                f"{where}: pred_verts and gt_verts must both be (T={pred.shape[0]}, V, 3), got "
                f"{pv.shape} and {gv.shape}"
            )
        valid = _as_array(self.valid, f"{where}: valid")
        if valid is not None:
            if valid.shape != (pred.shape[0],):
                raise ValueError(
                    f"{where}: valid must have shape ({pred.shape[0]},), got {valid.shape}"
                )
            if valid.dtype != np.bool_ and not np.isin(valid, (0, 1)).all():
                raise ValueError(f"{where}: valid must hold booleans or 0/1")
            valid = valid.astype(bool)
        for name, value in (("pred_joints", pred), ("gt_joints", gt), ("pred_verts", pv),
                            ("gt_verts", gv), ("valid", valid)):  # fmt: skip
            object.__setattr__(self, name, value)

    @property
    def num_frames(self) -> int:
        """T, all frames of the sequence (valid or not)."""
        return int(self.pred_joints.shape[0])


@dataclass(frozen=True, eq=False)  # holds arrays: compare fields explicitly
class EvalResult:
    """Aggregated metrics with their per-sequence values, per-frame curves and the protocol card.

    ``metrics`` and ``per_sequence[name]`` map metric names (``mpjpe``, ``pa_mpjpe``, ``accel``,
    ``accel_error``, ``vel_error``, ``pck150``, ``auc``, and ``pve`` when vertices were given) to
    values; ``per_frame[name][metric]`` are time-aligned arrays with NaN where a frame or term was
    excluded (positional metrics (T,), velocity (T−1,), acceleration (T−2,)).
    ``n_frames`` counts the evaluated (valid) frames, ``n_accel_terms`` the acceleration terms,
    ``n_seam_terms`` those of them that cross a window seam of the protocol's plan
    (:meth:`WindowPlan.seam_terms`) and ``seam_fraction`` = n_seam_terms / n_accel_terms.
    """

    metrics: Mapping[str, float]
    per_sequence: Mapping[str, Mapping[str, float]]
    per_frame: Mapping[str, Mapping[str, np.ndarray]]
    n_frames: int
    n_sequences: int
    n_accel_terms: int
    card: str
    protocol: Protocol
    n_seam_terms: int = 0
    seam_fraction: float = float("nan")

    def to_dict(self) -> dict:
        """A JSON-serialisable summary (without the per-frame curves)."""
        return {
            "metrics": dict(self.metrics),
            "per_sequence": {k: dict(v) for k, v in self.per_sequence.items()},
            "n_frames": self.n_frames,
            "n_sequences": self.n_sequences,
            "n_accel_terms": self.n_accel_terms,
            "n_seam_terms": self.n_seam_terms,
            "seam_fraction": self.seam_fraction,
            "card": self.card,
        }


_POSITIONAL = ("mpjpe", "pa_mpjpe", "pck150", "auc", "pve")
_TEMPORAL = ("accel", "accel_error", "vel_error")


def _curves(seq: EvalSequence, protocol: Protocol, valid: np.ndarray) -> dict[str, np.ndarray]:
    """Per-frame (or per-term) metric arrays of one sequence, NaN where excluded."""
    pelvis = protocol.pelvis
    # Excluded frames may hold anything (NaN in real data): zero them; their terms are dropped.
    keep = valid[:, None, None]
    pred = np.where(keep, seq.pred_joints, 0.0)
    gt = np.where(keep, seq.gt_joints, 0.0)

    def masked(values: np.ndarray) -> np.ndarray:
        return np.where(valid, values, np.nan)

    pa_errors = metrics.pa_joint_errors(pred, gt)
    curves = {
        "mpjpe": masked(metrics.mpjpe_per_frame(pred, gt, pelvis)),
        "pa_mpjpe": masked(pa_errors.mean(axis=-1)),
        "pck150": masked(metrics.pck_from_errors(pa_errors)),
        "auc": masked(metrics.auc_from_errors(pa_errors)),
    }
    if seq.pred_verts is not None:
        pred_verts = np.where(keep, seq.pred_verts, 0.0)
        gt_verts = np.where(keep, seq.gt_verts, 0.0)
        curves["pve"] = masked(metrics.pve_per_frame(pred_verts, gt_verts))
    t = seq.num_frames
    scale = protocol.time_scale
    curves["accel"] = (
        metrics.accel_per_frame(pred, valid, pelvis) * scale**2 if t >= 3 else np.empty(0)
    )
    curves["accel_error"] = (
        metrics.accel_error_per_frame(pred, gt, valid, pelvis) * scale**2 if t >= 3 else np.empty(0)
    )
    curves["vel_error"] = (
        metrics.velocity_error_per_frame(pred, gt, valid, pelvis) * scale if t >= 2 else np.empty(0)
    )
    return curves


def _sums(curves: Mapping[str, np.ndarray]) -> dict[str, tuple[float, int]]:
    out = {}
    for key, values in curves.items():
        kept = values[~np.isnan(values)]
        out[key] = (float(kept.sum()), int(kept.size))
    return out


def _validate(sequences: list[EvalSequence], protocol: Protocol) -> None:
    if not sequences:
        raise ValueError("sequences: nothing to evaluate (empty)")
    names = [s.name for s in sequences]
    dupes = sorted({n for n in names if names.count(n) > 1})
    if dupes:
        raise ValueError(f"sequences: duplicate names {dupes}")
    for seq in sequences:
        if not isinstance(seq, EvalSequence):
            raise TypeError(f"sequences: expected EvalSequence items, got {type(seq).__name__}")
        if seq.pred_joints.shape[1] != protocol.num_joints:
            raise ValueError(
                f"sequence {seq.name!r}: joint_set={protocol.joint_set} expects J="
                f"{protocol.num_joints}, got J={seq.pred_joints.shape[1]}"
            )
        valid = seq.valid if (protocol.use_valid_mask and seq.valid is not None) else None
        for key in ("pred_joints", "gt_joints", "pred_verts", "gt_verts"):
            value = getattr(seq, key)
            if (
                value is not None
                and not np.isfinite(value if valid is None else value[valid]).all()
            ):
                raise ValueError(
                    f"sequence {seq.name!r}: {key} has NaN or infinite values in evaluated frames"
                )
    with_verts = [s.name for s in sequences if s.pred_verts is not None]
    if with_verts and len(with_verts) != len(sequences):
        missing = sorted(set(names) - set(with_verts))
        raise ValueError(f"sequences: vertices given for some sequences but not for {missing}")


def evaluate(sequences: Iterable[EvalSequence], protocol: Protocol) -> EvalResult:
    """Score every sequence under ``protocol`` and aggregate frame-weighted.

    Positional metrics average over all evaluated frames of all sequences; ``accel``,
    ``accel_error`` and ``vel_error`` average over all kept terms (each weighted by its count).
    The card (and ``seam_fraction``) reports how many of the kept acceleration terms cross a
    seam of the protocol's windows, for sequences whose frames all got a prediction.
    With ``use_valid_mask``, frames whose ``valid`` is False are excluded and terms touching them
    dropped; a sequence without a mask counts all its frames. A metric with no term at all (e.g.
    every sequence shorter than 3 frames for acceleration) is NaN and logged as a warning.
    """
    sequences = list(sequences)
    _validate(sequences, protocol)
    per_frame: dict[str, dict[str, np.ndarray]] = {}
    per_sequence: dict[str, dict[str, float]] = {}
    totals: dict[str, list[float]] = {}
    n_seam = 0
    for seq in sequences:
        valid = np.ones(seq.num_frames, dtype=bool)
        if protocol.use_valid_mask and seq.valid is not None:
            valid = seq.valid
        curves = _curves(seq, protocol, valid) if valid.any() else {}
        if "accel_error" in curves:
            kept = ~np.isnan(curves["accel_error"])
            n_seam += int((protocol.plan(seq.num_frames).seam_terms() & kept).sum())
        per_frame[seq.name] = curves
        sums = _sums(curves)
        per_sequence[seq.name] = {
            k: (s / n if n else float("nan")) for k, (s, n) in sums.items()
        } | {"n_frames": int(valid.sum())}
        for key, (s, n) in sums.items():
            acc = totals.setdefault(key, [0.0, 0])
            acc[0] += s
            acc[1] += n
    keys = [k for k in _POSITIONAL + _TEMPORAL if k in totals]
    result_metrics = {
        k: (totals[k][0] / totals[k][1] if totals[k][1] else float("nan")) for k in keys
    }
    for key, value in result_metrics.items():
        if np.isnan(value):
            log.warning("evaluate: no frame or term left for metric %s", key)
    n_frames = sum(int(v["n_frames"]) for v in per_sequence.values())
    if n_frames == 0:
        raise ValueError("evaluate: every frame of every sequence is invalid; nothing to score")
    n_accel = int(totals.get("accel_error", [0.0, 0])[1])
    seam_fraction = n_seam / n_accel if n_accel else float("nan")
    card = (
        f"{protocol.card()} | {100 * seam_fraction:.1f} % of accel terms across a window seam | "
        f"{n_frames} frames, {len(sequences)} sequences"
    )
    log.info("evaluate: %s", card)
    return EvalResult(
        metrics=MappingProxyType(result_metrics),
        per_sequence=MappingProxyType(per_sequence),
        per_frame=MappingProxyType(per_frame),
        n_frames=n_frames,
        n_sequences=len(sequences),
        n_accel_terms=n_accel,
        card=card,
        protocol=protocol,
        n_seam_terms=n_seam,
        seam_fraction=seam_fraction,
    )
