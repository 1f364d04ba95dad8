"""Judge each claim of ``ablations/claims.yaml`` on the built tables, by one rule for all.

:data:`RULE` is the rule, stated once (the claims page prints it as it is): per part, paired
per-seed quantities, their 95 % Student t interval (n − 1 dof) against the claim's threshold,
*holds* / *fails* / *inconclusive* (always inconclusive at n = 1), *not run* when the rows have no
done seed in common; a claim combines its parts (any not run → not run, any fails → fails, all
hold → holds, else inconclusive). :func:`t_interval`, :func:`decide` and :func:`combine` are the
rule's three steps; :func:`judge_part` and :func:`judge_claims` apply it to built tables (rows
read by table and row id; a configuration in several tables is the same artifacts in each).
"""

from __future__ import annotations

import math
import statistics
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace

from scipy import stats

from meva.report.claims import Claim, ClaimPart
from meva.report.tables import Cell, Table, TableRow

__all__ = ["CONFIDENCE", "RULE", "VERDICTS", "ClaimVerdict", "PartVerdict", "RowValue",
           "combine", "decide", "judge_claims", "judge_part", "t_interval"]  # fmt: skip

CONFIDENCE = 0.95
VERDICTS = ("holds", "fails", "inconclusive", "not run")
RULE = (
    "Per part, the seeds done for every row it reads are paired, and the part's quantity is "
    "computed per seed: the difference row − than (in the metric's unit), or the relative "
    "difference 100 · (row / than − 1) (in % of than) where the claim is relative; a contrast "
    "subtracts a second pair's. Its 95 % interval is the Student t interval of the mean over "
    "the n paired seeds (mean ± t(0.975, n − 1) · s / √n). The part **holds** when the whole "
    "interval is on the claimed side of the threshold (0; the claimed size, e.g. −50 % for "
    '"at least 50 % below"; or the margin of an "equal or better"), **fails** when the whole '
    "interval is on the other side, and is **inconclusive** when the interval contains the "
    "threshold, or when n = 1 (one seed gives no interval). A part whose rows have no seed done "
    "in common (or no counterpart for this data) is **not run**, never a verdict. A claim is "
    "not run when any part is, else fails when any part fails, else holds when every part "
    "holds, else inconclusive."
)


@dataclass(frozen=True)
class RowValue:
    """One row a part reads: ours over its done seeds (mean, sample std, n) and the paper's."""

    row: str
    label: str
    mean: float | None
    std: float | None
    n: int
    paper: float | None


@dataclass(frozen=True)
class PartVerdict:
    """A part judged: the per-seed quantities, their interval, the paper's value, the verdict."""

    part: ClaimPart
    where: str  # "Table 4 · 3DPW · MPJPE"
    rows: tuple[RowValue, ...]
    metric_unit: str
    metric_decimals: int
    seeds: tuple[int, ...]
    quantities: tuple[float, ...]
    interval: tuple[float, float] | None
    paper: float | None
    n_requested: int
    verdict: str
    reason: str = ""
    keys: tuple[str, ...] = ()
    stale: tuple[str, ...] = ()  # the paired runs whose source changed since: "row 'meva' seed 0"

    @property
    def n(self) -> int:
        return len(self.quantities)

    @property
    def unit(self) -> str:
        """The quantity's unit: the metric's, or % for a relative part."""
        return "%" if self.part.scale == "relative" else self.metric_unit

    @property
    def decimals(self) -> int:
        return 1 if self.part.scale == "relative" else self.metric_decimals

    @property
    def mean(self) -> float | None:
        return statistics.fmean(self.quantities) if self.quantities else None

    @property
    def stale_note(self) -> str:
        """What the part says of the stale runs it pairs ('' when none): all stale, or mixed."""
        if not self.stale:
            return ""
        paired = len(set(self.part.rows)) * len(self.seeds)
        every = len(self.stale) == paired
        mix = "every paired run is stale" if every else "mixes stale and fresh seeds"
        return f"{mix}: {', '.join(self.stale)} (source changed since it ran)"


@dataclass(frozen=True)
class ClaimVerdict:
    """A claim judged on one corpus: its parts and the combined verdict."""

    claim: Claim
    corpus: str
    parts: tuple[PartVerdict, ...]
    verdict: str

    @property
    def n(self) -> int:
        """The fewest paired seeds of any part (0 when a part is not run)."""
        return min(p.n for p in self.parts)

    @property
    def n_requested(self) -> int:
        return max(p.n_requested for p in self.parts)

    @property
    def stale(self) -> tuple[str, ...]:
        """The stale runs (row and seed) any part pairs, each once."""
        return tuple(dict.fromkeys(s for p in self.parts for s in p.stale))


def t_interval(values: Sequence[float], confidence: float = CONFIDENCE) -> tuple[float, float]:
    """The two-sided Student t interval of the mean of ``values`` (n ≥ 2, n − 1 dof)."""
    n = len(values)
    if n < 2:
        raise ValueError(f"a t interval needs at least 2 values, got {n}")
    half = stats.t.ppf(0.5 + confidence / 2, n - 1) * statistics.stdev(values) / math.sqrt(n)
    mean = statistics.fmean(values)
    return mean - half, mean + half


def decide(interval: tuple[float, float] | None, threshold: float, below: bool) -> str:
    """The verdict of one part from its interval (None: fewer than two seeds)."""
    if interval is None:
        return "inconclusive"
    low, high = interval
    if below:
        return "holds" if high < threshold else "fails" if low > threshold else "inconclusive"
    return "holds" if low > threshold else "fails" if high < threshold else "inconclusive"


def combine(verdicts: Sequence[str]) -> str:
    """A claim's verdict from its parts' (see :data:`RULE`)."""
    for verdict in ("not run", "fails"):
        if verdict in verdicts:
            return verdict
    return "holds" if all(v == "holds" for v in verdicts) else "inconclusive"


def _effect(a: float, b: float, scale: str) -> float:
    return a - b if scale == "absolute" else 100.0 * (a / b - 1.0)


def _quantity(part: ClaimPart, values: Sequence[float]) -> float:
    """The part's quantity from its rows' values (in :attr:`ClaimPart.rows` order)."""
    effect = _effect(values[0], values[1], part.scale)
    return effect - _effect(values[2], values[3], part.scale) if part.minus else effect


def _row_value(row: TableRow, cell: Cell) -> RowValue:
    return RowValue(row.spec.id, row.spec.label, cell.mean, cell.std, cell.n, cell.paper)


def _paper_quantity(part: ClaimPart, cells: Sequence[Cell]) -> float | None:
    """The part's quantity on the paper's numbers (None: one of them is not reported)."""
    papers = [c.paper for c in cells]
    if any(p is None for p in papers):
        return None
    if part.scale == "relative" and any(p <= 0 for p in papers):
        return None
    return _quantity(part, papers)


def _paired(cells: Sequence[Cell]) -> tuple[tuple[int, ...], list[list[float]]]:
    """The seeds done for every cell, and per such seed the cells' values."""
    by_seed = [dict(zip(c.seeds, c.values, strict=True)) for c in cells]
    seeds = tuple(sorted(set.intersection(*(set(b) for b in by_seed))))
    return seeds, [[b[s] for b in by_seed] for s in seeds]


def _not_run_reason(rows: Sequence[TableRow], cells: Sequence[Cell]) -> str:
    pairs = list(zip(rows, cells, strict=True))
    missing = [f"row '{r.spec.id}': {c.empty or r.state}" for r, c in pairs if c.n == 0]
    if missing:
        return "; ".join(missing)
    return "no seed is done for every row: " + "; ".join(
        f"row '{r.spec.id}' seeds {list(c.seeds)}" for r, c in pairs)  # fmt: skip


def judge_part(part: ClaimPart, table: Table) -> PartVerdict:
    """Judge one part on ``table`` (the built table it names)."""
    by_id = {r.spec.id: r for r in table.rows}
    rows = [by_id[r] for r in part.rows]
    cells = [r.cells[(part.dataset, part.metric)] for r in rows]
    metric = next(m for m in table.spec.metrics if m.id == part.metric)
    dataset = next(d for d in table.spec.datasets if d.id == part.dataset)
    n_requested = max(r.n_requested for r in rows)
    judged = PartVerdict(
        part=part, where=f"{table.spec.title.split(' — ')[0]} · {dataset.paper} · {metric.label}",
        rows=tuple(_row_value(r, c) for r, c in zip(rows, cells, strict=True)),
        metric_unit=metric.unit, metric_decimals=metric.decimals, seeds=(), quantities=(),
        interval=None, paper=_paper_quantity(part, cells), n_requested=n_requested,
        verdict="not run",
    )  # fmt: skip
    seeds, values = _paired(cells)
    if not seeds:
        return replace(judged, reason=_not_run_reason(rows, cells))
    if part.scale == "relative" and any(v <= 0 for vs in values for v in vs):
        return replace(judged, seeds=seeds, verdict="inconclusive",
                       reason="a value <= 0: no relative difference")  # fmt: skip
    quantities = tuple(_quantity(part, vs) for vs in values)
    interval = t_interval(quantities) if len(quantities) >= 2 else None
    notes = ["one seed: no interval"] if interval is None else []
    if len(seeds) < n_requested:
        notes.append(f"{len(seeds)} of {n_requested} requested seeds paired")
    keys = [k for c in cells for s, k in zip(c.seeds, c.keys, strict=True) if s in seeds]
    judged = replace(judged, seeds=seeds, quantities=quantities, interval=interval,
                     verdict=decide(interval, part.threshold, part.below),
                     keys=tuple(dict.fromkeys(keys)), stale=_stale(rows, cells, seeds))  # fmt: skip
    notes += [judged.stale_note] if judged.stale else []
    return replace(judged, reason="; ".join(notes))


def _stale(
    rows: Sequence[TableRow], cells: Sequence[Cell], seeds: Sequence[int]
) -> tuple[str, ...]:
    """The paired runs (row, seed) that are stale, each once."""
    found = [f"row '{r.spec.id}' seed {s}" for r, c in zip(rows, cells, strict=True)
             for s in c.stale_seeds if s in seeds]  # fmt: skip
    return tuple(dict.fromkeys(found))


def judge_claims(claims: Sequence[Claim], tables: Mapping[str, Table],
                 corpus: str) -> tuple[ClaimVerdict, ...]:  # fmt: skip
    """Judge ``claims`` on ``tables`` (name → built table; every table a claim names)."""
    verdicts = []
    for claim in claims:
        missing = [t for t in claim.tables if t not in tables]
        if missing:
            raise ValueError(f"claim '{claim.id}' reads table(s) {missing}, which were not built")
        parts = tuple(judge_part(p, tables[p.table]) for p in claim.parts)
        verdicts.append(ClaimVerdict(claim, corpus, parts, combine([p.verdict for p in parts])))
    return tuple(verdicts)
