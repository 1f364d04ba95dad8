"""Evaluation: metrics, the evaluation protocol, windowed long-sequence inference, post-filters.

Modules, one concern each: :mod:`~.metrics` (MPJPE, PA-MPJPE, PVE, acceleration, velocity, PCK,
AUC), :mod:`~.protocol` (:class:`Protocol`, :func:`evaluate`), :mod:`~.windows` (window plans and
:func:`run_windowed`), :mod:`~.filters` (rotation post-filters), :mod:`~.figures` (plots; import it
explicitly, it loads matplotlib).
"""

from meva.evaluation.filters import FILTERS, make_filter
from meva.evaluation.protocol import EvalResult, EvalSequence, Protocol, evaluate
from meva.evaluation.windows import SEAM_MODES, WindowPlan, plan_windows, run_windowed

__all__ = [
    "FILTERS",
    "SEAM_MODES",
    "EvalResult",
    "EvalSequence",
    "Protocol",
    "WindowPlan",
    "evaluate",
    "make_filter",
    "plan_windows",
    "run_windowed",
]
