"""The paper's figures, drawn from files the eval stage leaves in its artifacts.

Each figure of ``ablations/figures.yaml`` has a ``kind`` whose builder knows which artifact file
it reads (the eval stage writes both: :func:`meva.training.eval_stage.run_eval_stage`). Until a
run is done, or when its artifact lacks that file (evaluated by an older version, or a model
without the output), the figure is reported as not available with the reason (never drawn from
anything else). Keys are ``"<test set>/<sequence>/<array>"``, where ``<sequence>`` is the name
``per_sequence.json`` uses, ``<dataset>/<sequence name>`` (e.g. ``wild/wild/seq003/...``); the
builders split a key at its first and last ``/``.

- ``accel_over_time`` (supp. Fig. 1) reads ``per_frame.npz`` of each row's eval artifact:
  ``".../accel_error"``, the per-term acceleration error (T−2,) in the protocol's units, NaN
  where a term was dropped (``.../mpjpe`` (T,) is there too, unused). The window seams come
  from the artifact's own eval config (:meth:`meva.evaluation.Protocol.plan`).
- ``coarse_vs_fine`` (Fig. 4) reads ``coarse_fine.npz`` of MEVA's eval artifact:
  ``".../gt_joints"``, ``".../vme_joints"`` and ``".../mrr_joints"``, each (T, 14, 3) common-14
  joints in metres (ground truth, NaN on frames the protocol excludes; the coarse VME motion
  decoded by the VAE, stitched and post-filtered like the output and posed with its shape; the
  refined MRR output, the joints the metrics were computed from).

Both draw the longest sequence of the figure's test set. Drawing uses matplotlib's Agg canvas.
:func:`array_requests` names what a figure's runs must record in the ledger to be redrawn from
it (``ledger_arrays``, :mod:`meva.report.figure_arrays`).
"""

from __future__ import annotations

import logging
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from meva.report.compose import RowIssue, RunPlan
from meva.report.figure_arrays import (
    COARSE_FINE_FILE,
    COARSE_FINE_PARTS,
    PER_FRAME_FILE,
    array_request,
    longest_sequence,
)
from meva.report.results import RunResult
from meva.report.specs import FigureSpec

__all__ = ["COARSE_FINE_FILE", "PER_FRAME_FILE", "FigureOutcome", "array_requests",
           "build_figure", "plot_coarse_vs_fine"]  # fmt: skip

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class FigureOutcome:
    """A drawn figure (``path``) or the reason it is not available, and the keys it read."""

    spec: FigureSpec
    path: Path | None
    reason: str
    keys: tuple[str, ...] = ()
    commands: tuple[str, ...] = ()

    @property
    def available(self) -> bool:
        return self.path is not None


class _UnavailableError(Exception):
    """Raised inside a builder: the figure cannot be drawn, and why."""


def _load_npz(result: RunResult, name: str, test_set: str) -> dict[str, np.ndarray]:
    """The arrays of ``name`` from the run's eval artifact, or from its ledger record (which
    holds just the arrays a figure reads, of the test sets its run was asked for)."""
    record = result.record
    if record is not None and not record.holds_arrays(name, test_set):
        raise _UnavailableError(
            f"the ledger record {record.run_id} of eval {result.plan.key} holds no {name} "
            f"arrays of {test_set}: its run was not asked for them (ledger_arrays; it was no "
            "figure's run then); `python src/report.py run_missing=true` reruns it for the figure"
        )
    recorded = None if record is None else record.arrays(name)
    if recorded is not None:
        return recorded
    artifact_path = result.plan.runs_dir / "eval" / result.plan.key
    path = artifact_path / name
    if result.record is not None or not path.is_file():
        other = (" (or its model is not MEVA: only MEVA has a coarse VME motion)"
                 if name == COARSE_FINE_FILE else "")  # fmt: skip
        raise _UnavailableError(
            f"the eval artifact {result.plan.key} has no {name}: it was evaluated before the "
            f"eval stage wrote {name}{other}; delete eval/{result.plan.key} from the run store "
            "and rerun the row to re-evaluate it (the trained model is reused)"
        )
    try:
        with np.load(path, allow_pickle=False) as data:
            return {k: np.asarray(data[k]) for k in data.files}
    except (OSError, ValueError) as error:
        raise _UnavailableError(
            f"{name} of eval artifact {result.plan.key} is unreadable: {error}"
        ) from error


def _sequences(arrays: Mapping[str, np.ndarray], test_set: str, part: str) -> dict[str, np.ndarray]:
    """``sequence → array`` of one test set from ``<test set>/<sequence>/<part>`` keys (the
    sequence may hold ``/``: it is ``<dataset>/<sequence name>``)."""
    prefix, suffix = f"{test_set}/", f"/{part}"
    return {k[len(prefix) : -len(suffix)]: v for k, v in arrays.items()
            if k.startswith(prefix) and k.endswith(suffix)}  # fmt: skip


def _eval_config(result: RunResult) -> Mapping:
    from meva.store import RunStore

    if result.record is not None:
        return result.record.read_config()["config"]["eval"]
    document = RunStore(result.plan.runs_dir).artifact("eval", result.plan.key).read_config()
    return document["config"]["eval"]


def _accel_over_time(spec: FigureSpec, results: Sequence[RunResult], path: Path) -> Path:
    from meva.evaluation.figures import plot_accel_error_over_time
    from meva.evaluation.protocol import Protocol

    test_set = _test_set(spec, results[0])
    per_row = []
    for result in results:
        curves = _sequences(_load_npz(result, PER_FRAME_FILE, test_set), test_set,
                            "accel_error")  # fmt: skip
        if not curves:
            raise _UnavailableError(
                f"{PER_FRAME_FILE} of {result.plan.key} has no {test_set} curves"
            )
        per_row.append(curves)
    common = set.intersection(*(set(c) for c in per_row))
    if not common:
        raise _UnavailableError(f"the rows' {PER_FRAME_FILE} files share no {test_set} sequence")
    name = longest_sequence({s: per_row[0][s] for s in common})
    eval_cfg = _eval_config(results[0])
    frames = per_row[0][name].size + 2
    seams = Protocol.from_mapping(eval_cfg).plan(frames).seams
    labels = {r.plan.row_id: row.label for r in results for row in spec.rows
              if row.id == r.plan.row_id}  # fmt: skip
    curves = {labels[r.plan.row_id]: c[name] for r, c in zip(results, per_row, strict=True)}
    units = str(eval_cfg.get("accel_units", "mm/frame^2")).replace("^2", "²")
    title = f"{spec.title}\n{name}"  # <dataset>/<sequence>; the dataset is the test set
    return plot_accel_error_over_time(
        curves, path, seams=seams, fps=float(eval_cfg["fps"]), units=units, title=title
    )


def plot_coarse_vs_fine(
    gt: np.ndarray, vme: np.ndarray, mrr: np.ndarray, joint: int, path: Path, fps: float,
    title: str, joint_name: str,
) -> Path:  # fmt: skip
    """Plot one joint's pelvis-relative trajectory (x, y, z, in mm) for the ground truth, the
    coarse VME and the refined MRR motion, and both outputs' per-frame acceleration error.

    ``gt``, ``vme``, ``mrr``: (T, 14, 3) common-14 joints in metres (T ≥ 3). Returns ``path``.
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    from meva.evaluation.metrics import accel_error_per_frame, align_by_pelvis

    arrays = {"ground truth": gt, "VME (coarse)": vme, "MRR (refined)": mrr}
    colours = dict(zip(arrays, ("C0", "C1", "C2"), strict=True))  # the same in every panel
    for label, array in arrays.items():
        if array.ndim != 3 or array.shape[1:] != (14, 3) or array.shape != gt.shape:
            raise ValueError(f"{label}: expected (T, 14, 3) like the ground truth {gt.shape}, "
                             f"got {array.shape}")  # fmt: skip
    if gt.shape[0] < 3:
        raise ValueError(f"expected at least 3 frames, got {gt.shape[0]}")
    t = np.arange(gt.shape[0]) / fps
    fig = Figure(figsize=(9.0, 8.0), dpi=120)
    FigureCanvasAgg(fig)
    axes = fig.subplots(4, 1, sharex=True)
    for label, array in arrays.items():
        trajectory = align_by_pelvis(array)[:, joint] * 1000.0
        for axis in range(3):
            axes[axis].plot(t, trajectory[:, axis], linewidth=1.0, label=label,
                            color=colours[label])  # fmt: skip
    for axis, name in enumerate("xyz"):
        axes[axis].set_ylabel(f"{joint_name} {name} (mm)")
        axes[axis].grid(True, alpha=0.3)
    for label in ("VME (coarse)", "MRR (refined)"):
        error = accel_error_per_frame(arrays[label], gt)
        axes[3].plot(t[1:-1], error, linewidth=1.0, label=label, color=colours[label])
    axes[3].set_ylabel("accel. error (mm/frame²)")
    axes[3].set_xlabel("time (s)")
    axes[3].grid(True, alpha=0.3)
    axes[0].legend(loc="upper right", fontsize="small")
    axes[3].legend(loc="upper right", fontsize="small")
    axes[0].set_title(title)
    fig.tight_layout()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, format="png")
    log.info("Wrote %s", path)
    return path


def _coarse_vs_fine(spec: FigureSpec, results: Sequence[RunResult], path: Path) -> Path:
    from meva.geometry.joints import COMMON14_NAMES

    joint_name = spec.joint or "rwrist"
    if joint_name not in COMMON14_NAMES:
        raise _UnavailableError(f"joint {joint_name!r} is not a common-14 joint {COMMON14_NAMES}")
    result = results[0]
    test_set = _test_set(spec, result)
    arrays = _load_npz(result, COARSE_FINE_FILE, test_set)
    parts = {p: _sequences(arrays, test_set, p) for p in COARSE_FINE_PARTS}
    common = set.intersection(*(set(v) for v in parts.values()))
    if not common:
        raise _UnavailableError(
            f"{COARSE_FINE_FILE} of {result.plan.key} has no {test_set} sequence with all of "
            f"{list(COARSE_FINE_PARTS)}"
        )
    name = longest_sequence({s: parts["gt_joints"][s] for s in common})
    fps = float(_eval_config(result).get("fps", 30.0))
    return plot_coarse_vs_fine(*(parts[p][name] for p in COARSE_FINE_PARTS),
                               COMMON14_NAMES.index(joint_name), path, fps,
                               f"{spec.title}\n{name}", joint_name)  # fmt: skip


_BUILDERS: dict[str, Callable[[FigureSpec, Sequence[RunResult], Path], Path]] = {
    "accel_over_time": _accel_over_time,
    "coarse_vs_fine": _coarse_vs_fine,
}
_FILES = {"accel_over_time": PER_FRAME_FILE, "coarse_vs_fine": COARSE_FINE_FILE}  # kind → file


def array_requests(spec: FigureSpec, plans: Sequence[RunPlan | RowIssue]) -> list[str]:
    """The ``ledger_arrays`` entries of figure ``spec`` drawn from ``plans`` (its rows): each
    row's eval key, the file its kind reads and its test set (none for an unknown kind)."""
    name = _FILES.get(spec.kind)
    return [array_request(p.key, name, test_set) for p in plans
            if name is not None and isinstance(p, RunPlan)
            and (test_set := spec.source(p.data_name)) is not None]  # fmt: skip


def _test_set(spec: FigureSpec, result: RunResult) -> str:
    test_set = spec.source(result.plan.data_name)
    if test_set is None:
        raise _UnavailableError(f"no test set named for data {result.plan.data_name!r} "
                           f"(test_set: {spec.test_set})")  # fmt: skip
    return test_set


def build_figure(
    spec: FigureSpec, runs: Sequence[RunResult | RowIssue], out_dir: Path
) -> FigureOutcome:
    """Draw ``spec`` into ``<out_dir>/figures/<id>.png`` from ``runs`` (one per figure row).

    When it cannot be drawn, a PNG left by an earlier report is removed, so ``reports/`` never
    shows a figure its store no longer backs.
    """
    path = Path(out_dir) / "figures" / f"{spec.id}.png"
    issues = [r for r in runs if isinstance(r, RowIssue)]
    if (
        spec.kind not in _BUILDERS
        or issues
        or not all(isinstance(r, RunResult) and r.done for r in runs)
    ):
        path.unlink(missing_ok=True)
    if spec.kind not in _BUILDERS:
        return FigureOutcome(spec, None, f"unknown figure kind {spec.kind!r}; known: "
                             f"{sorted(_BUILDERS)}")  # fmt: skip
    if issues:
        return FigureOutcome(spec, None, "; ".join(i.message for i in issues))
    results = [r for r in runs if isinstance(r, RunResult)]
    keys = tuple(r.plan.key for r in results)
    pending = [r for r in results if not r.done]
    if pending:
        reasons = "; ".join(f"row '{r.plan.row_id}' {r.state}" + (f" ({r.reason})" if r.reason
                            else "") for r in pending)  # fmt: skip
        return FigureOutcome(spec, None, reasons, keys, tuple(r.plan.command for r in pending))
    try:
        return FigureOutcome(spec, _BUILDERS[spec.kind](spec, results, path), "", keys)
    except _UnavailableError as why:
        path.unlink(missing_ok=True)
        return FigureOutcome(spec, None, str(why), keys)
