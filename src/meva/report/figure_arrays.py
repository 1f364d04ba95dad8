"""The array files the figures read from eval artifacts, which arrays in them, and the requests
that name what an eval run records of them in its ledger record.

Shared by :mod:`meva.report.figures` (which draws them), :mod:`meva.report.generate` (which asks
the runs a figure draws to record them) and :mod:`meva.report.ledger` (which records exactly
these arrays, so a figure is redrawn from a ledger record as from the artifact). The names are
the ones :func:`meva.training.eval_stage.run_eval_stage` writes (not imported from there: that
loads Lightning). Keys inside a file are ``"<test set>/<sequence>/<array>"``. A figure draws one
sequence of its test set, :func:`longest_sequence`; a record keeps just that one per requested
test set.

A request (an entry of the run config's ``ledger_arrays`` list) is ``"<eval key>:<file>:<test
set>"``: the eval run of that key records the drawn sequence of that file and test set. One list
serves every run of a multirun (each run picks its own key's entries, :func:`requested_arrays`),
so the seeds of one sweep need no different command lines.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sized

__all__ = ["COARSE_FINE_FILE", "COARSE_FINE_PARTS", "FIGURE_ARRAYS", "PER_FRAME_FILE",
           "array_request", "longest_sequence", "requested_arrays"]  # fmt: skip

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


def array_request(key: str, name: str, test_set: str) -> str:
    """The request that eval run ``key`` records file ``name``'s drawn arrays of ``test_set``."""
    if name not in FIGURE_ARRAYS:
        raise ValueError(f"{name!r} is no figure file; known: {sorted(FIGURE_ARRAYS)}")
    return f"{key}:{name}:{test_set}"


def requested_arrays(requests: Iterable[str], key: str) -> dict[str, tuple[str, ...]]:
    """File → the test sets (sorted) that ``requests`` ask eval run ``key`` to record; other
    keys' entries are ignored. Raises ``ValueError`` naming a malformed entry."""
    wanted: dict[str, set[str]] = {}
    for entry in requests:
        parts = str(entry).split(":", 2)
        if len(parts) != 3 or parts[1] not in FIGURE_ARRAYS or not all(parts):
            raise ValueError(f"ledger_arrays entry {entry!r}: expected '<eval key>:<file>:<test "
                             f"set>' with a file of {sorted(FIGURE_ARRAYS)}")  # fmt: skip
        if parts[0] == key:
            wanted.setdefault(parts[1], set()).add(parts[2])
    return {name: tuple(sorted(sets)) for name, sets in sorted(wanted.items())}
