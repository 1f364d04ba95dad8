"""Build one paper table from the run store, and write it as Markdown and CSV.

:func:`build_table` takes a :class:`~meva.report.specs.TableSpec` and, per row, the looked-up runs
(one per seed; :mod:`meva.report.results`) or the reason the row could not be planned. Each cell
(row × dataset × metric) is the mean ± sample std over the seeds whose artifact is done, with n;
a row with none done shows its state (``not run``, ``failed``, ``running``, ``interrupted``,
``broken``, ``invalid``, ``no data``: a file or folder it reads is absent, which is not a
problem of the table) in every cell, with the reason under "Runs". The paper's value sits beside
ours (``–`` where the paper reports none, ``missing in spec`` where the spec lacks it).

Both writers are deterministic (no clock, rows and runs in spec order): regenerating from the
same store gives the same files. Every number in them comes from a done artifact whose key is
listed (Markdown: "Runs"; CSV: the ``keys`` column).
"""

from __future__ import annotations

import csv
import io
import math
import statistics
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

from omegaconf import OmegaConf

from meva.report.compose import RowIssue
from meva.report.results import MissingMetricError, RunResult, metric_value
from meva.report.specs import DatasetSpec, MetricSpec, RowSpec, TableSpec

__all__ = ["Cell", "Table", "TableContext", "TableRow", "build_table", "escape_cell",
           "format_number", "full_precision", "render_csv", "render_markdown",
           "write_page"]  # fmt: skip

CSV_FIELDS = ("table", "row_id", "label", "dataset", "paper_dataset", "ours_source", "metric",
              "unit", "ours_mean", "ours_std", "n", "n_requested", "paper", "status", "keys",
              "seeds")  # fmt: skip
_STATE_ORDER = ("failed", "broken", "unreadable", "running", "interrupted", "not run")


@dataclass(frozen=True)
class Cell:
    """One (row, dataset, metric): ours over the done seeds, and the paper's value."""

    values: tuple[float, ...]
    keys: tuple[str, ...]
    seeds: tuple[int, ...]
    paper: float | None
    paper_note: str = ""  # '' (a value), 'not reported', 'missing in spec', 'not in paper'
    source: str | None = None
    empty: str = ""  # what ours shows without values: a state, 'no counterpart', 'missing'
    stale_seeds: tuple[int, ...] = ()  # the seeds among ``seeds`` whose run is stale

    @property
    def n(self) -> int:
        return len(self.values)

    @property
    def mean(self) -> float | None:
        return statistics.fmean(self.values) if self.values else None

    @property
    def std(self) -> float | None:
        return statistics.stdev(self.values) if len(self.values) >= 2 else None


@dataclass(frozen=True)
class TableRow:
    """A row of the built table: its spec, state, cells and the runs behind them."""

    spec: RowSpec
    state: str
    cells: Mapping[tuple[str, str], Cell]
    results: tuple[RunResult, ...]
    issues: tuple[RowIssue, ...]
    n_done: int
    n_requested: int
    facts: Mapping[str, str] = field(default_factory=dict)
    flags: tuple[str, ...] = ()
    notes: Mapping[tuple[str, str], Cell] = field(default_factory=dict)  # note_metrics' cells

    @property
    def label(self) -> str:
        """The row's label with its flags, e.g. ``MEVA (selected on test)``."""
        return self.spec.label + "".join(f" ({f})" for f in self.flags)


@dataclass(frozen=True)
class TableContext:
    """What the page says about how it was made (no machine paths: they are made relative;
    no commit of the checkout writing it: a page rebuilt from the ledger in a later clone is
    the same file, and each run's commit is in "Runs")."""

    experiment: str
    overrides: tuple[str, ...]
    runs_dir: str
    command: str
    not_run_commands: tuple[str, ...] = ()


@dataclass(frozen=True)
class Table:
    """A built table: rows in spec order and every problem found on the way."""

    spec: TableSpec
    rows: tuple[TableRow, ...]
    problems: tuple[str, ...]


def _paper(row: RowSpec, dataset: DatasetSpec, metric: MetricSpec) -> tuple[float | None, str]:
    if not row.in_paper:
        return None, "not in paper"
    values = row.paper.get(dataset.paper)
    if values is None or metric.id not in values:
        return None, "missing in spec"
    value = values[metric.id]
    return value, "" if value is not None else "not reported"


def _row_state(row: RowSpec, results: Sequence[RunResult], issues: Sequence[RowIssue]) -> str:
    if row.reported_only:
        return "reported"
    if issues:
        return "no data" if all(i.no_data for i in issues) else "invalid"
    done = sum(r.done for r in results)
    if done == len(results):
        return "done"
    if done:
        return "partly done"
    states = {r.state for r in results}
    return next(s for s in _STATE_ORDER if s in states)


def _cell(
    spec: TableSpec, row: RowSpec, dataset: DatasetSpec, metric: MetricSpec,
    results: Sequence[RunResult], state: str, problems: list[str],
) -> Cell:  # fmt: skip
    paper, paper_note = _paper(row, dataset, metric)
    if row.reported_only:
        return Cell((), (), (), paper, paper_note, empty="reported only")
    sources = {dataset.source(r.plan.data_name) for r in results}
    source = next(iter(sources)) if len(sources) == 1 else None
    if not results or (source is None and len(sources) == 1):
        note = state if state in ("invalid", "no data") else "no counterpart"
        return Cell((), (), (), paper, paper_note, source, empty=note)
    values, keys, seeds, stale = [], [], [], []
    for result in results:
        src = dataset.source(result.plan.data_name)
        if not result.done or src is None:
            continue
        try:
            values.append(metric_value(result.metrics, spec.stage, src, metric.id, row.method))
        except MissingMetricError as error:
            problems.append(f"row '{row.id}' seed {result.plan.seed} ({result.plan.stage} "
                            f"{result.plan.key}): {error}")  # fmt: skip
            continue
        keys.append(result.plan.key)
        seeds.append(result.plan.seed)
        if result.stale:
            stale.append(result.plan.seed)
    empty = "" if values else ("missing" if any(r.done for r in results) else state)
    return Cell(tuple(values), tuple(keys), tuple(seeds), paper, paper_note, source, empty,
                tuple(stale))  # fmt: skip


SELECTED_ON_TEST = "selected on test"


def row_flags(results: Sequence[RunResult]) -> tuple[str, ...]:
    """Warnings a row's label carries: ``selected on test`` when any of its runs validated
    (selected its checkpoint) on a test database (``video.select_on_test=true``); ``stale``
    when the source of a done run changed since it ran, ``not reproduced`` when a verification
    of one failed (:attr:`RunResult.flags`; "Runs" says which run and why)."""
    selected = any(
        OmegaConf.select(r.plan.cfg, "video.select_on_test", default=False) is True for r in results
    )
    flags = {f for r in results if r.done for f in r.flags}
    ledger = tuple(f for f in ("stale", "not reproduced") if f in flags)
    return ((SELECTED_ON_TEST,) if selected else ()) + ledger


def build_table(
    spec: TableSpec,
    runs: Mapping[str, Sequence[RunResult | RowIssue]],
    config_facts: Mapping[str, Mapping[str, str]] | None = None,
) -> Table:
    """Aggregate ``runs`` (row id → one lookup or issue per seed) into the table of ``spec``."""
    problems = [str(p) for p in spec.problems]
    rows = []
    for row in spec.rows:
        entries = runs.get(row.id, ())
        results = tuple(e for e in entries if isinstance(e, RunResult))
        issues = tuple(e for e in entries if isinstance(e, RowIssue))
        problems += sorted({i.message for i in issues if not i.no_data})
        state = _row_state(row, results, issues)
        cells = {
            (d.id, m.id): _cell(spec, row, d, m, results, state, problems)
            for d in spec.datasets
            for m in spec.metrics
        }
        # An artifact older than a note metric just shows it as missing: not a table problem.
        notes = {(d.id, m.id): _cell(spec, row, d, m, results, state, [])
                 for d in spec.datasets for m in spec.note_metrics}  # fmt: skip
        rows.append(TableRow(row, state, cells, results, issues, sum(r.done for r in results),
                             len(entries), (config_facts or {}).get(row.id, {}),
                             row_flags(results), notes))  # fmt: skip
    return Table(spec, tuple(rows), tuple(dict.fromkeys(problems)))


# ----------------------------------------------------------------------------------------------
# Writers


def escape_cell(text: str) -> str:
    """Text safe inside a Markdown table cell (pipes escaped, one line)."""
    return " ".join(str(text).split()).replace("|", "\\|")


def format_number(value: float | None, decimals: int) -> str:
    """A value for a Markdown cell at ``decimals`` places; empty for None or non-finite."""
    return "" if value is None or not math.isfinite(value) else f"{value:.{decimals}f}"


def full_precision(value: float | None) -> str:
    """A value for the CSV: every digit (the shortest text that reads back as the same float)."""
    return "" if value is None or not math.isfinite(value) else repr(float(value))


def _ours_text(cell: Cell, metric: MetricSpec) -> str:
    if cell.n == 0:
        return cell.empty or "not run"
    text = format_number(cell.mean, metric.decimals)
    return f"{text} ± {format_number(cell.std, metric.decimals)}" if cell.n >= 2 else text


def _paper_text(cell: Cell, metric: MetricSpec) -> str:
    if cell.paper_note == "not reported":
        return "–"
    return cell.paper_note if cell.paper is None else format_number(cell.paper, metric.decimals)


def _group(texts: list[str]) -> str:
    """Metric texts of one dataset: ``a / b / c``, or one word when every metric shares it."""
    return texts[0] if len(set(texts)) == 1 and not texts[0][:1].isdigit() else " / ".join(texts)


def _sources(table: Table, dataset: DatasetSpec) -> str:
    found = sorted({c.source for r in table.rows if not r.spec.reported_only
                    for (d, _), c in r.cells.items() if d == dataset.id and c.source})  # fmt: skip
    if found:
        return ", ".join(found)
    planned = any(r.results for r in table.rows)
    return "no counterpart" if planned or dataset.ours is None else "no row planned"


def _header(table: Table) -> list[str]:
    spec = table.spec
    lines = []
    head = ["row", *spec.config_columns]
    for d in spec.datasets:
        head += [f"{d.paper}: ours ({_sources(table, d)})", f"{d.paper}: paper"]
    head += ["n", "status"]
    lines.append("| " + " | ".join(head) + " |")
    lines.append("|" + "---|" * len(head))
    return lines


def _table_lines(table: Table) -> list[str]:
    spec = table.spec
    lines = _header(table)
    for row in table.rows:
        cells = [escape_cell(row.label),
                 *(escape_cell(row.facts.get(c, "")) for c in spec.config_columns)]  # fmt: skip
        for d in spec.datasets:
            cs = [(row.cells[(d.id, m.id)], m) for m in spec.metrics]
            cells += [_group([_ours_text(c, m) for c, m in cs]),
                      _group([_paper_text(c, m) for c, m in cs])]  # fmt: skip
        n = "" if row.spec.reported_only else f"{row.n_done}/{row.n_requested}"
        cells += [n, row.state]
        lines.append("| " + " | ".join(cells) + " |")
    return lines


def _protocol_lines(table: Table) -> list[str]:
    cards: dict[str, list[str]] = {}
    for row in table.rows:
        sources = {c.source for c in row.cells.values() if c.source}
        for result in row.results:
            for card in _cards(result, sources):
                cards.setdefault(card, [])
                if row.spec.id not in cards[card]:
                    cards[card].append(row.spec.id)
    if not cards:
        return ["No run is done yet: the protocol card appears with the first result."]
    if len({tuple(ids) for ids in cards.values()}) == 1:
        return [f"- `{card}`" for card in cards]
    return [f"- `{card}` (rows: {', '.join(ids)})" for card, ids in cards.items()]


def _cards(result: RunResult, sources: set[str]) -> list[str]:
    """The protocol card(s) of a done run, for the test sets / splits the table shows.

    eval: each test set's card with its frame and sequence counts (``metrics.json``'s
    ``counts``, or ``per_sequence.json`` for older artifacts: :attr:`RunResult.test_cards`) and
    the training recipe where ``metrics.json`` names it (``recipe``), else
    the protocol line of ``metrics.json``; vae: its protocol mapping as one line, with each
    split's frames.
    """
    protocol = result.metrics.get("protocol") if result.done else None
    if protocol is None:
        return []
    shown = {k: v for k, v in result.test_cards.items() if k in sources}
    recipe = result.metrics.get("recipe")  # eval artifacts since issue #20
    if shown:
        tail = f" | recipe: {recipe}" if isinstance(recipe, str) else ""
        return [f"{name}: {card}{tail}" for name, card in sorted(shown.items())]
    if isinstance(protocol, str):
        return [protocol]
    if not isinstance(protocol, dict):
        return [str(protocol)]
    parts = [f"{k}={v}" for k, v in sorted(protocol.items()) if not isinstance(v, dict | list)]
    units = protocol.get("units")
    if isinstance(units, dict):
        parts.append("units " + ", ".join(f"{k} {v}" for k, v in sorted(units.items())))
    splits = result.metrics.get("splits")
    if isinstance(splits, dict):
        frames = [f"{s} {splits[s].get('frames')}" for s in sorted(sources) if isinstance(
            splits.get(s), dict) and "frames" in splits[s]]  # fmt: skip
        if frames:
            parts.append("frames " + ", ".join(frames))
    return [" | ".join(parts)]


def _runs_lines(table: Table, context: TableContext) -> list[str]:
    stage = "vae" if table.spec.stage == "vae" else "all"
    report = " ".join(context.overrides)
    lines = [
        f"Each run is `python src/run.py experiment={context.experiment} stage={stage}"
        f"{' ' + report if report else ''} <row overrides> seed=<seed>` from the project root; "
        "keys name its artifacts `<run store>/<stage>/<key>/` (upstream stages first); the "
        "commit is the code that produced the table stage's artifact.",
        "",
        "| row | seed | state | keys | commit | row overrides | reason |",
        "|---|---|---|---|---|---|---|",
    ]
    for row in table.rows:
        overrides = escape_cell(" ".join(f"`{o}`" for o in row.spec.overrides)) or "none"
        for issue in row.issues:
            lines.append(f"| {row.spec.id} | {issue.seed} | {issue.state} | | | {overrides} | "
                         f"{escape_cell(issue.message)} |")  # fmt: skip
        for r in row.results:
            keys = ", ".join(f"{stage} `{key}`" for stage, key in r.plan.keys.items())
            reason = r.reason or (r.notes if r.done else "")
            lines.append(f"| {row.spec.id} | {r.plan.seed} | {r.state} | {keys} | {r.commit} | "
                         f"{overrides} | {escape_cell(reason)} |")  # fmt: skip
    return lines


def _setup_lines(table: Table, context: TableContext) -> list[str]:
    data = sorted({r.plan.data_summary() for row in table.rows for r in row.results})
    absent = sorted({i.absent for row in table.rows for i in row.issues if i.no_data})
    if absent:
        data.append(f"not on this machine ({'; '.join(absent)})")
    metrics = ", ".join(f"{m.label} ({m.unit})" for m in table.spec.metrics)
    notes = [f"{d.paper}: {d.note}" for d in table.spec.datasets if d.note]
    overrides = " ".join(context.overrides) or "none"
    lines = [
        f"- Cells: {' / '.join(m.label for m in table.spec.metrics)}, lower is better; {metrics}."
        " Ours: mean ± sample std over the n done seeds of the requested ones; paper: as "
        "published (– not reported).",
        f"- Size preset: `experiment={context.experiment}`; report overrides: {overrides}; "
        f"seeds requested: {', '.join(map(str, _requested_seeds(table))) or 'none'}.",
        f"- Data: {'; '.join(data) if data else 'no row planned'}.",
        f"- Reads the `{table.spec.stage}` stage's `metrics.json` from the run store "
        f"`{context.runs_dir}`, else from the run's record in the results ledger (`ledger/`).",
    ]
    lines += [f"- {n}" for n in notes]
    return lines


def _notes_lines(table: Table) -> list[str]:
    """The ``note_metrics`` per row and dataset: ours only (the paper reports none)."""
    metrics = table.spec.note_metrics
    if not metrics:
        return []
    units = ", ".join(f"{m.label} ({m.unit})" for m in metrics)
    lines = ["## Notes", "", f"Not in the paper; ours as in the table (mean ± std over the done "
             f"seeds): {units}.", ""]  # fmt: skip
    for row in table.rows:
        if row.spec.reported_only:
            continue
        for d in table.spec.datasets:
            cs = [(row.notes[(d.id, m.id)], m) for m in metrics]
            texts = [_ours_text(c, m) for c, m in cs]
            source = cs[0][0].source or "no counterpart"
            if len(set(texts)) == 1 and not texts[0][:1].isdigit():  # one state for all
                values = texts[0]
            else:
                values = " / ".join(f"{m.label} {t}" for (_, m), t in zip(cs, texts, strict=True))
            lines.append(f"- {escape_cell(row.label)}, {d.paper} ({source}): {values}")
    return [*lines, ""]


def _requested_seeds(table: Table) -> list[int]:
    return sorted({r.plan.seed for row in table.rows for r in row.results}
                  | {i.seed for row in table.rows for i in row.issues})  # fmt: skip


def render_markdown(table: Table, context: TableContext) -> str:
    """The table's Markdown page: the table, setup, protocol, runs, not-run commands, problems."""
    spec = table.spec
    out = [f"# {spec.title}", "", spec.caption, "", *_table_lines(table), "",
           *_setup_lines(table, context), "", *_notes_lines(table), "## Protocol", "",
           *_protocol_lines(table), "",
           "## Runs", "", *_runs_lines(table, context), ""]  # fmt: skip
    if context.not_run_commands:
        out += ["## Not run yet", "", "Each command runs the missing rows (from the project "
                "root); `python src/report.py run_missing=true` runs them all.", "", "```bash",
                *context.not_run_commands, "```", ""]  # fmt: skip
    if table.problems:
        out += ["## Problems", "", *(f"- {p}" for p in table.problems), ""]
    out += [f"Generated by `{context.command}` from the spec `ablations/{spec.path.name}`.", ""]
    return "\n".join(out)


def render_csv(table: Table) -> str:
    """One line per (row, dataset, metric): ours (mean, std, n), the paper's value, the keys."""
    stream = io.StringIO()
    writer = csv.DictWriter(stream, fieldnames=CSV_FIELDS, lineterminator="\n")
    writer.writeheader()
    for row in table.rows:
        for d in table.spec.datasets:
            for m in table.spec.metrics:
                cell = row.cells[(d.id, m.id)]
                writer.writerow({
                    "table": table.spec.name, "row_id": row.spec.id, "label": row.label,
                    "dataset": d.id, "paper_dataset": d.paper, "ours_source": cell.source or "",
                    "metric": m.id, "unit": m.unit, "ours_mean": full_precision(cell.mean),
                    "ours_std": full_precision(cell.std), "n": cell.n,
                    "n_requested": "" if row.spec.reported_only else row.n_requested,
                    "paper": _paper_text(cell, m), "status": cell.empty or row.state,
                    "keys": ";".join(cell.keys), "seeds": ";".join(map(str, cell.seeds)),
                })  # fmt: skip
    return stream.getvalue()


def write_page(out_dir: Path, name: str, markdown: str, csv_text: str) -> tuple[Path, Path]:
    """Write ``<out_dir>/<name>.md`` and ``<name>.csv`` (creating ``out_dir``); returns both."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    md, csv_path = out_dir / f"{name}.md", out_dir / f"{name}.csv"
    md.write_text(markdown, encoding="utf-8")
    csv_path.write_text(csv_text, encoding="utf-8")
    return md, csv_path


def write_table(table: Table, context: TableContext, out_dir: Path) -> tuple[Path, Path]:
    """Write ``<out_dir>/<name>.md`` and ``.csv``; returns both paths."""
    return write_page(out_dir, table.spec.name, render_markdown(table, context), render_csv(table))
