"""The array files the figures read from eval artifacts, and which arrays in them.

Shared by :mod:`meva.report.figures` (which draws them) and :mod:`meva.report.ledger` (which
records exactly these arrays, so a figure is redrawn from a ledger record as from the artifact).
The names are the ones :func:`meva.training.eval_stage.run_eval_stage` writes (not imported from
there: that loads Lightning). Keys inside a file are ``"<test set>/<sequence>/<array>"``. A
figure draws one sequence of its test set, :func:`longest_sequence`; a record keeps just that
one per test set.
"""

from __future__ import annotations

from collections.abc import Mapping, Sized

__all__ = ["COARSE_FINE_FILE", "COARSE_FINE_PARTS", "FIGURE_ARRAYS", "PER_FRAME_FILE",
           "longest_sequence"]  # fmt: skip

PER_FRAME_FILE = "per_frame.npz"
COARSE_FINE_FILE = "coarse_fine.npz"
COARSE_FINE_PARTS = ("gt_joints", "vme_joints", "mrr_joints")
# File → the array names (a key's last part) some figure builder reads.
FIGURE_ARRAYS: dict[str, tuple[str, ...]] = {
    PER_FRAME_FILE: ("accel_error",),
    COARSE_FINE_FILE: COARSE_FINE_PARTS,
}


def longest_sequence(arrays: Mapping[str, Sized]) -> str:
    """The sequence a figure draws: the longest (frames = ``len``), the first by name on a tie."""
    return max(sorted(arrays), key=lambda name: len(arrays[name]))
