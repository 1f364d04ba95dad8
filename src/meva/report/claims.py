"""The paper's claims as data: ``ablations/claims.yaml``, each claim a comparison of table rows.

A claim has an ``id``, the ``statement`` (the paper's claim in words), ``cite`` (where the paper
makes it) and ``parts``. Each part compares rows of one table on one metric of one dataset:

- ``table``: a table spec's name in ``ablations/``; ``dataset``: one of its dataset ids (both may
  be given once on the claim and overridden per part); ``metric`` (one metric id) or ``metrics``
  (a list: one part per metric, in that order);
- ``row`` and ``than``: row ids. The part's quantity, per seed, is the effect
  ``e = row − than`` (``scale: absolute``, the default, in the metric's unit) or
  ``e = 100 · (row / than − 1)`` (``scale: relative``, in % of ``than``);
- ``minus: {row, than}``: a contrast. The quantity is ``e(row, than) − e(minus.row, minus.than)``
  on the same scale ("helps VIBE more than MEVA");
- ``direction``: ``lower`` (quantity < −size), ``higher`` (quantity > size), with ``size`` ≥ 0
  the claimed size (default 0: only the sign is claimed), or ``not_higher`` (quantity < margin)
  and ``not_lower`` (quantity > −margin), with ``margin`` ≥ 0 required: "equal or better" is
  "not worse by more than the margin". Sizes and margins are in the part's scale (the metric's
  unit, or % of ``than``).

Every metric of the suite is an error (lower is better), so "A beats B" is ``row: A, than: B,
direction: lower``. :func:`load_claims` checks every name against the table specs and raises
:class:`ClaimError` naming the file, the claim, the part and the key: a claim that is written
wrong gets no verdict, never a silent default.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from meva.report.specs import CLAIMS_FILE, ID_PATTERN, SpecError, TableSpec, read_spec_file

__all__ = ["CLAIMS_FILE", "DIRECTIONS", "SCALES", "Claim", "ClaimError", "ClaimPart",
           "load_claims"]  # fmt: skip

DIRECTIONS = ("lower", "higher", "not_higher", "not_lower")
SCALES = ("absolute", "relative")
_CLAIM_KEYS = {"id", "statement", "cite", "table", "dataset", "parts"}
_PART_KEYS = {"table", "dataset", "metric", "metrics", "row", "than", "minus", "direction",
              "scale", "size", "margin"}  # fmt: skip


class ClaimError(SpecError):
    """A claim that cannot be judged as written (the message names file, claim, part and key)."""


@dataclass(frozen=True)
class ClaimPart:
    """One comparison: ``row`` against ``than`` (minus a second pair, for a contrast) on one
    metric of one dataset of one table; see the module docstring for the quantity."""

    table: str
    dataset: str
    metric: str
    row: str
    than: str
    direction: str
    scale: str = "absolute"
    size: float = 0.0
    margin: float = 0.0
    minus: tuple[str, str] | None = None

    @property
    def threshold(self) -> float:
        """The value the quantity is claimed to be beyond (in the part's scale)."""
        return {
            "lower": 0.0 - self.size,
            "higher": self.size,
            "not_higher": self.margin,
            "not_lower": 0.0 - self.margin,
        }[self.direction]  # 0.0 - 0.0 is 0.0, not -0.0

    @property
    def below(self) -> bool:
        """Whether the claimed side is below :attr:`threshold` (else above)."""
        return self.direction in ("lower", "not_higher")

    @property
    def rows(self) -> tuple[str, ...]:
        """Every row the part reads: row, than (, minus row, minus than)."""
        return (self.row, self.than, *(self.minus or ()))

    @property
    def unit_is_percent(self) -> bool:
        return self.scale == "relative"

    def on_claimed_side(self, quantity: float) -> bool:
        """Whether one value of the quantity satisfies the claim (strictly)."""
        return quantity < self.threshold if self.below else quantity > self.threshold

    def claimed(self, unit: str) -> str:
        """The claim as an inequality, e.g. ``< -50 %`` or ``< 0 mm``."""
        unit = "%" if self.unit_is_percent else unit
        return f"{'<' if self.below else '>'} {self.threshold:g} {unit}"


@dataclass(frozen=True)
class Claim:
    """A claim of the paper: its words, where the paper makes it, and its parts."""

    id: str
    statement: str
    cite: str
    parts: tuple[ClaimPart, ...]

    @property
    def tables(self) -> tuple[str, ...]:
        """The tables the claim reads, in first-use order."""
        return tuple(dict.fromkeys(p.table for p in self.parts))


class _Where:
    """Names the place of a mistake: file, claim, part."""

    def __init__(self, path: Path) -> None:
        self.file = Path(path).name

    def error(self, message: str, *parts: str) -> ClaimError:
        return ClaimError(", ".join([self.file, *parts]) + f": {message}")


def _text(item: Mapping, key: str, where: _Where, *parts: str) -> str:
    value = item.get(key)
    if not isinstance(value, str) or not value.strip():
        raise where.error(f"'{key}' must be a non-empty string, got {value!r}", *parts)
    return " ".join(value.split())


def _number(item: Mapping, key: str, where: _Where, *parts: str) -> float:
    value = item[key]
    number = isinstance(value, int | float) and not isinstance(value, bool)
    if not number or not math.isfinite(value) or value < 0:
        raise where.error(f"'{key}' must be a finite number >= 0, got {value!r}", *parts)
    return float(value)


def _known(value: Any, known: list[str], key: str, what: str, where: _Where, *parts: str) -> str:
    """``value`` if it is one of ``known``, else an error naming ``key`` and what it must be."""
    if value not in known:
        raise where.error(f"'{key}': {value!r} is not a {what}; expected one of {known}", *parts)
    return value


def _spec(name: Any, specs: Mapping[str, TableSpec | str], where: _Where, *parts: str) -> TableSpec:
    if name is None:
        raise where.error("'table' is missing (give it on the claim or the part)", *parts)
    name = _known(name, sorted(specs), "table", "table spec in ablations/", where, *parts)
    spec = specs[name]
    if isinstance(spec, str):
        raise where.error(f"table {name!r} cannot be read: {spec}", *parts)
    return spec


def _row(spec: TableSpec, row_id: Any, key: str, where: _Where, *parts: str) -> str:
    rows = {r.id: r for r in spec.rows}
    _known(row_id, list(rows), key, f"row of {spec.name}", where, *parts)
    if rows[row_id].reported_only:
        raise where.error(f"'{key}': row {row_id!r} of {spec.name} is reported only (a cited "
                          "method the suite does not run): it cannot be compared",
                          *parts)  # fmt: skip
    return row_id


def _compared(item: Mapping, spec: TableSpec, where: _Where,
              *at: str) -> tuple[str, str, tuple[str, str] | None]:  # fmt: skip
    """The part's rows: ``row``, ``than`` and the optional ``minus`` pair."""
    row = _row(spec, item.get("row"), "row", where, *at)
    than = _row(spec, item.get("than"), "than", where, *at)
    minus = item.get("minus")
    if minus is not None:
        if not isinstance(minus, dict) or set(minus) != {"row", "than"}:
            raise where.error(f"'minus' must be a mapping with 'row' and 'than', got {minus!r}",
                              *at)  # fmt: skip
        minus = (_row(spec, minus["row"], "minus.row", where, *at),
                 _row(spec, minus["than"], "minus.than", where, *at))  # fmt: skip
    pairs = [(row, than), *([minus] if minus else [])]
    if any(a == b for a, b in pairs):
        raise where.error(f"a row is compared with itself: {pairs}", *at)
    return row, than, minus


def _bound(item: Mapping, where: _Where, *at: str) -> tuple[str, str, float, float]:
    """The part's ``direction``, ``scale``, ``size`` and ``margin``."""
    direction = _known(item.get("direction"), list(DIRECTIONS), "direction", "direction", where,
                       *at)  # fmt: skip
    scale = _known(item.get("scale", "absolute"), list(SCALES), "scale", "scale", where, *at)
    sized = direction in ("lower", "higher")
    wrong = "margin" if sized else "size"
    if wrong in item:
        raise where.error(f"direction {direction!r} takes {'size' if sized else 'margin'}, not "
                          f"{wrong}", *at)  # fmt: skip
    if not sized and "margin" not in item:
        raise where.error(f"direction {direction!r} needs 'margin' (how much worse still counts "
                          "as equal, in the part's scale)", *at)  # fmt: skip
    size = _number(item, "size", where, *at) if "size" in item else 0.0
    margin = _number(item, "margin", where, *at) if "margin" in item else 0.0
    return direction, scale, size, margin


def _parts(item: Mapping, claim: Mapping, specs: Mapping[str, TableSpec | str], where: _Where,
           *at: str) -> list[ClaimPart]:  # fmt: skip
    """One part of ``claims.yaml``: one :class:`ClaimPart` per metric it names."""
    unknown = sorted(set(item) - _PART_KEYS)
    if unknown:
        raise where.error(f"unknown key(s) {unknown}; expected {sorted(_PART_KEYS)}", *at)
    spec = _spec(item.get("table", claim.get("table")), specs, where, *at)
    dataset = _known(item.get("dataset", claim.get("dataset")), [d.id for d in spec.datasets],
                     "dataset", f"dataset of {spec.name}", where, *at)  # fmt: skip
    if next(d for d in spec.datasets if d.id == dataset).ours is None:
        raise where.error(f"dataset {dataset!r} of {spec.name} has no counterpart in the suite "
                          "(ours: null): nothing to compare", *at)  # fmt: skip
    if ("metric" in item) == ("metrics" in item):
        raise where.error("give exactly one of 'metric' (an id) and 'metrics' (a list)", *at)
    metrics = item["metrics"] if "metrics" in item else [item["metric"]]
    if not isinstance(metrics, list) or not metrics:
        raise where.error(f"'metrics' must be a non-empty list, got {metrics!r}", *at)
    for metric in metrics:
        _known(metric, [m.id for m in spec.metrics], "metric", f"metric of {spec.name}", where,
               *at)  # fmt: skip
    row, than, minus = _compared(item, spec, where, *at)
    direction, scale, size, margin = _bound(item, where, *at)
    return [ClaimPart(spec.name, dataset, m, row, than, direction, scale, size, margin, minus)
            for m in metrics]  # fmt: skip


def _claim(item: Any, i: int, specs: Mapping[str, TableSpec | str], where: _Where) -> Claim:
    if not isinstance(item, dict):
        raise where.error(f"'claims' item {i} must be a mapping, got {item!r}")
    claim_id = item.get("id")
    if not isinstance(claim_id, str) or not ID_PATTERN.fullmatch(claim_id):
        raise where.error(f"'claims' item {i}: 'id' must be a lower-case identifier, "
                          f"got {claim_id!r}")  # fmt: skip
    at = f"claim '{claim_id}'"
    unknown = sorted(set(item) - _CLAIM_KEYS)
    if unknown:
        raise where.error(f"unknown key(s) {unknown}; expected {sorted(_CLAIM_KEYS)}", at)
    parts = item.get("parts")
    if not isinstance(parts, list) or not parts:
        raise where.error(f"'parts' must be a non-empty list, got {parts!r}", at)
    judged: list[ClaimPart] = []
    for j, part in enumerate(parts, 1):
        if not isinstance(part, dict):
            raise where.error(f"must be a mapping, got {part!r}", at, f"part {j}")
        judged += _parts(part, item, specs, where, at, f"part {j}")
    return Claim(claim_id, _text(item, "statement", where, at), _text(item, "cite", where, at),
                 tuple(judged))  # fmt: skip


def load_claims(path: Path, specs: Mapping[str, TableSpec | str]) -> tuple[Claim, ...]:
    """Parse and check ``claims.yaml`` against ``specs`` (table name → its spec, or the reason
    it cannot be read); any mistake raises :class:`ClaimError` naming the file and the key."""
    path = Path(path)
    where = _Where(path)
    document = read_spec_file(path)
    if set(document) != {"claims"}:
        raise where.error(f"expected exactly one top-level key 'claims', got {sorted(document)}")
    items = document["claims"]
    if not isinstance(items, list) or not items:
        raise where.error(f"'claims' must be a non-empty list, got {items!r}")
    claims = tuple(_claim(item, i, specs, where) for i, item in enumerate(items))
    ids = [c.id for c in claims]
    dupes = sorted({i for i in ids if ids.count(i) > 1})
    if dupes:
        raise where.error(f"duplicate claim id(s) {dupes}")
    return claims
