"""Figures of evaluation results: per-frame acceleration error over time with window seams marked.

The figure of the paper's supplementary Fig. 1: non-overlapping windows make the acceleration
error spike at every seam. Curves are per-term arrays as returned by
:func:`meva.evaluation.metrics.accel_error_per_frame` (term t spans frames t, t+1, t+2 and is drawn
at its centre frame t+1; NaN terms are gaps). Seams are output frame indices, e.g.
:attr:`meva.evaluation.windows.WindowPlan.seams`. Drawing uses matplotlib's Agg canvas directly
(no pyplot state, no display needed).
"""

from __future__ import annotations

import logging
from collections.abc import Iterable, Mapping
from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

__all__ = ["plot_accel_error_over_time"]

log = logging.getLogger(__name__)


def plot_accel_error_over_time(
    curves: Mapping[str, np.ndarray],
    path: str | Path,
    seams: Iterable[int] = (),
    fps: float | None = None,
    units: str = "mm/frame²",
    title: str | None = None,
) -> Path:
    """Plot one or more per-term acceleration-error curves against time and save a PNG.

    ``curves`` maps a legend label to a (T−2,) array; ``seams`` are frames where windows change
    (dashed vertical lines); with ``fps`` the x axis is in seconds, otherwise in frames. Returns
    the written path (parent folders are created).
    """
    path = Path(path)
    if path.suffix.lower() != ".png":
        raise ValueError(f"path: expected a .png file name, got {str(path)!r}")
    if not curves:
        raise ValueError("curves: expected at least one labelled curve")
    if fps is not None and not fps > 0:
        raise ValueError(f"fps: expected a positive frame rate or None, got {fps!r}")
    scale = 1.0 / fps if fps else 1.0
    fig = Figure(figsize=(9.0, 3.2), dpi=120)
    FigureCanvasAgg(fig)
    ax = fig.add_subplot(1, 1, 1)
    for label, values in curves.items():
        values = np.asarray(values, dtype=np.float64)
        if values.ndim != 1 or values.size == 0:
            shape = values.shape
            raise ValueError(f"curves[{label!r}]: expected a non-empty 1-D array, got {shape}")
        ax.plot((np.arange(values.size) + 1) * scale, values, linewidth=1.0, label=label)
    for i, seam in enumerate(sorted(int(s) for s in seams)):
        ax.axvline(seam * scale, color="0.45", linestyle="--", linewidth=0.8,
                   label="window seam" if i == 0 else None)  # fmt: skip
    ax.set_xlabel("time (s)" if fps else "frame")
    ax.set_ylabel(f"acceleration error ({units})")
    ax.set_title(title or "Per-frame acceleration error")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="upper right", fontsize="small")
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, format="png")
    log.info("Wrote %s", path)
    return path
