"""Table and figure specs: the YAML files in ``ablations/`` that say what each paper table holds.

A table spec (one file per table, the file's stem is the table's name) names:

- ``title``, ``caption``; ``stage``: whose ``metrics.json`` the table reads (``vae`` or ``eval``);
- ``seeds``: the seeds the table averages over (mean ± std and n);
- ``metrics``: the columns inside each dataset (``id`` = the metric's key in ``metrics.json``,
  ``label``, ``unit``, optional ``decimals``);
- ``datasets``: ``id``, ``paper`` (the paper's dataset name), ``ours`` (the test set or split we
  score: a name, a mapping data name → name where it depends on the data (``video.name`` for
  ``eval`` tables, ``motion.name`` for ``vae`` tables), or null: no counterpart), ``note``;
- ``rows``: ``id``, ``label``, ``overrides`` (a list for ``src/run.py``), ``paper`` (mapping paper
  dataset name → metric id → value; null = the paper reports none), and optionally ``method``
  (``vae`` tables: which reconstruction to read, default ``vae``), ``in_paper: false`` (our own
  reference row, no paper values), ``reported_only: true`` (a cited method: paper values only),
  ``released: true`` (the authors' released checkpoint its overrides name through
  ``released.checkpoint``: run once, at the table's first seed, since it has no training seed;
  it reads real video features, so on the built-in benchmark it reads ``no data``);
- ``config_columns``: optional mapping column header → dotted config path shown per row;
- ``note_metrics``: optional metrics (as ``metrics``) the paper does not report, printed per row
  and dataset in the page's "Notes" section instead of as columns (e.g. the within-window motion);
- ``corpora``: optional variants of the whole table on other data: ``id``, ``label`` (what the
  variant's title says, e.g. the corpus), ``overrides`` (put before every row's own). The spec's
  own table runs on the experiment's data; each variant is a table of its own named
  ``<table>_<id>`` (:func:`corpus_variants`), with the same rows, datasets and paper values.

``ablations/claims.yaml`` holds the paper's claims (:mod:`meva.report.claims`).
``ablations/figures.yaml`` holds ``figures``: ``id``, ``kind``, ``title``, ``caption``, ``test_set``
(as a dataset's ``ours``), ``seed``, ``rows`` (as table rows, without paper values), ``joint``.

Loading never stops at the first slip: problems that leave the table buildable (a missing or
unknown paper value, an unknown key) are collected in ``spec.problems`` and printed with the table;
only a spec that cannot be read as a table at all raises :class:`SpecError`. Every message names
the spec file and, where it applies, the row and column.
"""

from __future__ import annotations

import math
import re
from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

from meva.documents import read_document

__all__ = [
    "CLAIMS_FILE",
    "FIGURES_FILE",
    "ID_PATTERN",
    "DatasetSpec",
    "FigureSpec",
    "MetricSpec",
    "RowSpec",
    "SpecError",
    "SpecProblem",
    "TableSpec",
    "VariantSpec",
    "corpus_variants",
    "load_figure_specs",
    "load_table_spec",
    "read_spec_file",
    "table_spec_paths",
]

FIGURES_FILE = "figures.yaml"
CLAIMS_FILE = "claims.yaml"  # read by meva.report.claims
STAGES = ("vae", "eval")
ID_PATTERN = re.compile(r"[a-z0-9][a-z0-9_]*")
_TABLE_KEYS = {"title", "caption", "stage", "seeds", "metrics", "datasets", "rows",
               "config_columns", "note_metrics", "corpora"}  # fmt: skip
_ROW_KEYS = {"id", "label", "overrides", "paper", "method", "in_paper", "reported_only", "note",
             "released"}  # fmt: skip
_FIGURE_KEYS = {"id", "kind", "title", "caption", "test_set", "seed", "rows", "joint"}


class SpecError(ValueError):
    """A spec that cannot be read as a table or figure at all (the message names the file)."""


@dataclass(frozen=True)
class SpecProblem:
    """A slip in a spec that leaves it usable: where (file, row, column) and what."""

    where: str
    message: str

    def __str__(self) -> str:
        return f"{self.where}: {self.message}"


@dataclass(frozen=True)
class MetricSpec:
    """One metric column: its key in ``metrics.json``, header label, unit and decimals."""

    id: str
    label: str
    unit: str
    decimals: int = 1


@dataclass(frozen=True)
class DatasetSpec:
    """One dataset column group: the paper's dataset and the test set / split that stands in."""

    id: str
    paper: str
    ours: str | Mapping[str, str] | None
    note: str | None = None

    def source(self, data_name: str) -> str | None:
        """Our test set or split for data ``data_name`` (None: no counterpart)."""
        if self.ours is None or isinstance(self.ours, str):
            return self.ours
        return self.ours.get(data_name)


@dataclass(frozen=True)
class RowSpec:
    """One row: its overrides for ``src/run.py`` and the paper's numbers for it."""

    id: str
    label: str
    overrides: tuple[str, ...] = ()
    paper: Mapping[str, Mapping[str, float | None]] = field(default_factory=dict)
    method: str = "vae"
    in_paper: bool = True
    reported_only: bool = False
    note: str | None = None
    released: bool = False

    def paper_value(self, dataset: str, metric: str) -> float | None:
        """The paper's value (None: not reported, or missing from the spec)."""
        return self.paper.get(dataset, {}).get(metric)


@dataclass(frozen=True)
class VariantSpec:
    """A table's variant on other data: the overrides put before each row's, and its label."""

    id: str
    label: str
    overrides: tuple[str, ...] = ()


@dataclass(frozen=True)
class TableSpec:
    """A parsed table spec; ``problems`` lists what is wrong but did not stop it loading."""

    name: str
    path: Path
    title: str
    caption: str
    stage: str
    seeds: tuple[int, ...]
    metrics: tuple[MetricSpec, ...]
    datasets: tuple[DatasetSpec, ...]
    rows: tuple[RowSpec, ...]
    config_columns: Mapping[str, str] = field(default_factory=dict)
    problems: tuple[SpecProblem, ...] = ()
    note_metrics: tuple[MetricSpec, ...] = ()
    corpora: tuple[VariantSpec, ...] = ()
    # Set on a variant built by corpus_variants: the spec it comes from, and its variant id.
    base: str | None = None
    variant: str | None = None


def corpus_variants(spec: TableSpec) -> list[TableSpec]:
    """The tables of ``spec``'s ``corpora``: each named ``<table>_<id>``, titled with the
    variant's label, every row's overrides preceded by the variant's (paper values unchanged)."""
    return [
        replace(
            spec,
            name=f"{spec.name}_{v.id}",
            title=f"{spec.title} ({v.label})",
            rows=tuple(
                replace(r, overrides=(*v.overrides, *r.overrides)) if not r.reported_only else r
                for r in spec.rows
            ),
            corpora=(),
            base=spec.name,
            variant=v.id,
        )
        for v in spec.corpora
    ]


@dataclass(frozen=True)
class FigureSpec:
    """A parsed figure spec (the builder of ``kind`` knows which artifact files it reads)."""

    id: str
    kind: str
    title: str
    caption: str
    test_set: str | Mapping[str, str] | None
    seed: int
    rows: tuple[RowSpec, ...]
    path: Path
    joint: str | None = None
    problems: tuple[SpecProblem, ...] = ()

    def source(self, data_name: str) -> str | None:
        """The test set the figure draws for data ``data_name``."""
        return DatasetSpec("fig", "", self.test_set).source(data_name)


def table_spec_paths(specs_dir: Path) -> list[Path]:
    """Every table spec in ``specs_dir`` (``*.yaml`` except ``figures.yaml`` and
    ``claims.yaml``): the paper's tables by name, then the supplementary ones (``supp_*``)."""
    specs_dir = Path(specs_dir)
    if not specs_dir.is_dir():
        raise FileNotFoundError(f"{specs_dir}: no such folder of table specs (ablations/)")
    paths = [p for p in specs_dir.glob("*.yaml") if p.name not in (FIGURES_FILE, CLAIMS_FILE)]
    return sorted(paths, key=lambda p: (p.stem.startswith("supp_"), p.stem))


def read_spec_file(path: Path) -> dict[str, Any]:
    """A spec file's YAML mapping; errors name the file (``SpecError``)."""
    path = Path(path)
    return read_document(
        path, "yaml", missing="no such spec file", label=path.name, error=SpecError
    )


class _Checker:
    """Collects problems while parsing one file; :meth:`fail` raises a fatal :class:`SpecError`."""

    def __init__(self, path: Path) -> None:
        self.file = Path(path).name
        self.problems: list[SpecProblem] = []

    def where(self, *parts: str) -> str:
        return ", ".join([self.file, *parts])

    def note(self, message: str, *parts: str) -> None:
        self.problems.append(SpecProblem(self.where(*parts), message))

    def fail(self, message: str, *parts: str) -> SpecError:
        return SpecError(f"{self.where(*parts)}: {message}")

    def unknown_keys(self, mapping: Mapping, known: set[str], *parts: str) -> None:
        unknown = sorted(set(mapping) - known)
        if unknown:
            self.note(f"unknown key(s) {unknown} ignored; expected {sorted(known)}", *parts)

    def text(self, mapping: Mapping, key: str, *parts: str, required: bool = True) -> str | None:
        value = mapping.get(key)
        if value is None and not required:
            return None
        if not isinstance(value, str) or not value.strip():
            raise self.fail(f"'{key}' must be a non-empty string, got {value!r}", *parts)
        return value.strip()

    def ident(self, mapping: Mapping, key: str, *parts: str) -> str:
        value = self.text(mapping, key, *parts)
        if not ID_PATTERN.fullmatch(value):
            raise self.fail(f"'{key}' must be a lower-case identifier, got {value!r}", *parts)
        return value

    def mappings(self, document: Mapping, key: str, *parts: str) -> list[Mapping]:
        value = document.get(key)
        if not isinstance(value, list) or not value:
            raise self.fail(f"'{key}' must be a non-empty list, got {value!r}", *parts)
        for i, item in enumerate(value):
            if not isinstance(item, dict):
                raise self.fail(f"'{key}' item {i} must be a mapping, got {item!r}", *parts)
        return value


def _metric(item: Mapping, check: _Checker) -> MetricSpec:
    metric_id = check.text(item, "id", "metrics")
    where = f"metric '{metric_id}'"
    check.unknown_keys(item, {"id", "label", "unit", "decimals"}, where)
    decimals = item.get("decimals", 1)
    if isinstance(decimals, bool) or not isinstance(decimals, int) or not 0 <= decimals <= 4:
        raise check.fail(f"'decimals' must be an int in 0..4, got {decimals!r}", where)
    return MetricSpec(metric_id, check.text(item, "label", where), check.text(item, "unit", where),
                      decimals)  # fmt: skip


def _ours(value: Any, check: _Checker, *parts: str) -> str | Mapping[str, str] | None:
    if value is None or isinstance(value, str):
        return value
    if isinstance(value, dict) and all(
        isinstance(k, str) and (v is None or isinstance(v, str)) for k, v in value.items()
    ):
        return {k: v for k, v in value.items() if v is not None}
    raise check.fail(
        f"expected a test set / split name, a mapping data name → name, or null; got {value!r}",
        *parts,
    )


def _dataset(item: Mapping, check: _Checker) -> DatasetSpec:
    dataset_id = check.ident(item, "id", "datasets")
    where = f"dataset '{dataset_id}'"
    check.unknown_keys(item, {"id", "paper", "ours", "note"}, where)
    if "ours" not in item:
        raise check.fail("'ours' is required (write null when nothing stands in)", where)
    return DatasetSpec(dataset_id, check.text(item, "paper", where), _ours(item["ours"], check,
                       where, "ours"), check.text(item, "note", where, required=False))  # fmt: skip


def _seeds(value: Any, check: _Checker, key: str = "seeds") -> tuple[int, ...]:
    if not isinstance(value, list) or not value:
        raise check.fail(f"'{key}' must be a non-empty list of ints >= 0, got {value!r}")
    if any(isinstance(s, bool) or not isinstance(s, int) or s < 0 for s in value):
        raise check.fail(f"'{key}' must hold ints >= 0, got {value!r}")
    if len(set(value)) != len(value):
        raise check.fail(f"'{key}' has duplicates: {value!r}")
    return tuple(value)


def _overrides(row: Mapping, check: _Checker, where: str) -> tuple[str, ...]:
    value = row.get("overrides")
    if not isinstance(value, list) or not all(isinstance(o, str) for o in value):
        raise check.fail(f"'overrides' must be a list of strings for src/run.py, got {value!r}",
                         where)  # fmt: skip
    for override in value:
        if (
            "=" not in override
            or override.startswith(("=", "-"))
            or any(c.isspace() for c in override)
        ):
            raise check.fail(f"override {override!r} is not of the form key=value (as src/run.py "
                             "takes it, without spaces)", where)  # fmt: skip
        if override.split("=", 1)[0].lstrip("+~") in ("seed", "stage", "experiment"):
            raise check.fail(f"override {override!r}: seed, stage and experiment are set by the "
                             "report (seeds: in the spec, experiment= on the command line)",
                             where)  # fmt: skip
    return tuple(value)


def _paper_values(
    row: Mapping, datasets: tuple[DatasetSpec, ...], metrics: tuple[MetricSpec, ...],
    check: _Checker, where: str,
) -> dict[str, dict[str, float | None]]:  # fmt: skip
    """The row's paper values; missing and unknown columns are problems naming them."""
    given = row.get("paper")
    if not isinstance(given, dict):
        check.note("'paper' is missing: every paper column of this row is unknown (give the "
                   "published values, null where the paper reports none, or in_paper: false)",
                   where)  # fmt: skip
        return {}
    names = [d.paper for d in datasets]
    for name in sorted(set(given) - set(names), key=str):
        check.note(f"unknown paper column {name!r}; the datasets' paper names are {names}", where)
    out: dict[str, dict[str, float | None]] = {}
    for name in names:
        values = given.get(name)
        if not isinstance(values, dict):
            check.note(f"paper values missing for column {name!r} (write null for a value the "
                       "paper does not report)", where)  # fmt: skip
            continue
        out[name] = {}
        for metric in metrics:
            column = f"column {name!r} / {metric.label}"
            if metric.id not in values:
                check.note(f"paper value missing for {column} (null = not reported)", where)
                continue
            value = values[metric.id]
            if value is not None and (isinstance(value, bool) or not isinstance(value, int | float)
                                      or not math.isfinite(value)):  # fmt: skip
                check.note(f"paper value for {column} must be a finite number or null, "
                           f"got {value!r}", where)  # fmt: skip
                continue
            out[name][metric.id] = None if value is None else float(value)
        for extra in sorted(set(values) - {m.id for m in metrics}, key=str):
            check.note(f"unknown metric {extra!r} in paper column {name!r}; the table's metrics "
                       f"are {[m.id for m in metrics]}", where)  # fmt: skip
    return out


def _row(item: Mapping, table: dict[str, Any], check: _Checker) -> RowSpec:
    row_id = check.ident(item, "id", "rows")
    where = f"row '{row_id}'"
    check.unknown_keys(item, _ROW_KEYS, where)
    label = check.text(item, "label", where)
    reported_only = bool(item.get("reported_only", False))
    in_paper = bool(item.get("in_paper", True))
    if reported_only and not in_paper:
        raise check.fail("a reported_only row must be in the paper (in_paper: true)", where)
    released = bool(item.get("released", False))
    if released and (
        reported_only
        or table["stage"] != "eval"
        or not any(str(o).startswith("released.checkpoint=") for o in item.get("overrides") or ())
    ):
        raise check.fail("a released row is run (not reported_only) in an eval table, with a "
                         "released.checkpoint=PATH override", where)  # fmt: skip
    if reported_only:
        if item.get("overrides"):
            raise check.fail("a reported_only row (a cited method) has no overrides to run", where)
        overrides: tuple[str, ...] = ()
    else:
        overrides = _overrides(item, check, where)
    method = item.get("method", "vae")
    if "method" in item and table["stage"] != "vae":
        raise check.fail("'method' applies to vae tables only", where)
    if not isinstance(method, str) or not ID_PATTERN.fullmatch(method):
        raise check.fail(f"'method' must be an identifier such as pca, got {method!r}", where)
    if not in_paper:
        if "paper" in item:
            check.note("in_paper: false, yet the row has paper values (ignored)", where)
        paper: dict[str, dict[str, float | None]] = {}
    else:
        paper = _paper_values(item, table["datasets"], table["metrics"], check, where)
    return RowSpec(row_id, label, overrides, paper, method, in_paper, reported_only,
                   check.text(item, "note", where, required=False), released)  # fmt: skip


def _unique(ids: list[str], what: str, check: _Checker) -> None:
    dupes = sorted({i for i in ids if ids.count(i) > 1})
    if dupes:
        raise check.fail(f"duplicate {what} id(s) {dupes}")


def _config_columns(value: Any, check: _Checker) -> dict[str, str]:
    if value is None:
        return {}
    if not isinstance(value, dict) or not all(
        isinstance(k, str) and isinstance(v, str) and v for k, v in value.items()
    ):
        raise check.fail(
            f"'config_columns' must map a header to a dotted config path, got {value!r}"
        )
    return dict(value)


def _variants(value: Any, check: _Checker) -> tuple[VariantSpec, ...]:
    if value is None:
        return ()
    variants = []
    for item in check.mappings({"corpora": value}, "corpora"):
        variant_id = check.ident(item, "id", "corpora")
        where = f"corpus variant '{variant_id}'"
        check.unknown_keys(item, {"id", "label", "overrides"}, where)
        variants.append(VariantSpec(variant_id, check.text(item, "label", where),
                                    _overrides(item, check, where)))  # fmt: skip
    _unique([v.id for v in variants], "corpus variant", check)
    return tuple(variants)


def load_table_spec(path: Path) -> TableSpec:
    """Parse and check one table spec; fatal mistakes raise :class:`SpecError` naming the file."""
    path = Path(path)
    document = read_spec_file(path)
    check = _Checker(path)
    check.unknown_keys(document, _TABLE_KEYS)
    stage = document.get("stage")
    if stage not in STAGES:
        raise check.fail(f"'stage' must be one of {list(STAGES)}, got {stage!r}")
    table: dict[str, Any] = {"stage": stage}
    table["metrics"] = tuple(_metric(m, check) for m in check.mappings(document, "metrics"))
    table["datasets"] = tuple(_dataset(d, check) for d in check.mappings(document, "datasets"))
    notes = document.get("note_metrics")
    notes = (
        ()
        if notes is None
        else tuple(_metric(m, check) for m in check.mappings(document, "note_metrics"))
    )
    _unique([m.id for m in (*table["metrics"], *notes)], "metric", check)
    _unique([d.id for d in table["datasets"]], "dataset", check)
    _unique([d.paper for d in table["datasets"]], "dataset paper name", check)
    rows = tuple(_row(r, table, check) for r in check.mappings(document, "rows"))
    _unique([r.id for r in rows], "row", check)
    corpora = _variants(document.get("corpora"), check)
    return TableSpec(
        name=path.stem,
        path=path,
        title=check.text(document, "title"),
        caption=check.text(document, "caption", required=False) or "",
        stage=stage,
        seeds=_seeds(document.get("seeds"), check),
        metrics=table["metrics"],
        datasets=table["datasets"],
        rows=rows,
        config_columns=_config_columns(document.get("config_columns"), check),
        problems=tuple(check.problems),
        note_metrics=notes,
        corpora=corpora,
    )


def _figure(item: Mapping, path: Path) -> FigureSpec:
    check = _Checker(path)
    figure_id = check.ident(item, "id", "figures")
    where = f"figure '{figure_id}'"
    check.unknown_keys(item, _FIGURE_KEYS, where)
    rows = []
    for row in check.mappings(item, "rows", where):
        row_id = check.ident(row, "id", where, "rows")
        row_where = f"{where}, row '{row_id}'"
        check.unknown_keys(row, {"id", "label", "overrides"}, row_where)
        rows.append(RowSpec(row_id, check.text(row, "label", row_where),
                            _overrides(row, check, row_where), in_paper=False))  # fmt: skip
    _unique([r.id for r in rows], f"{where} row", check)
    seed = item.get("seed", 0)
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise check.fail(f"'seed' must be an int >= 0, got {seed!r}", where)
    return FigureSpec(
        id=figure_id, kind=check.ident(item, "kind", where), title=check.text(item, "title", where),
        caption=check.text(item, "caption", where, required=False) or "",
        test_set=_ours(item.get("test_set"), check, where, "test_set"), seed=seed,
        rows=tuple(rows), path=path, joint=check.text(item, "joint", where, required=False),
        problems=tuple(check.problems),
    )  # fmt: skip


def load_figure_specs(path: Path) -> list[FigureSpec]:
    """Parse ``figures.yaml``; fatal mistakes raise :class:`SpecError` naming the file."""
    path = Path(path)
    document = read_spec_file(path)
    check = _Checker(path)
    figures = check.mappings(document, "figures")
    specs = [_figure(item, path) for item in figures]
    _unique([f.id for f in specs], "figure", check)
    return specs
