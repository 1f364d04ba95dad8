"""The report end to end: read the specs, plan every row, look it up, run what is missing, write
the tables, judge the claims.

:func:`generate` is what ``python src/report.py`` does. Each row is read from the run store
first and from the results ledger (``<out_dir>/ledger/``, :mod:`meva.report.ledger`) second;
``run_missing`` and ``rerun_stale`` runs record themselves there. It never stops at a bad spec
or a failed run: a spec that cannot be read gets a page saying why, a row that cannot be composed
or whose run failed is marked in its table with the reason, and the summary's ``ok`` is false.
The claims (``ablations/claims.yaml``) are judged on the tables built here; asking for a claim
builds the tables it reads.
"""

from __future__ import annotations

import logging
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

from meva.config_checks import REAL_VIDEO_SOURCES
from meva.report.claims import Claim, load_claims
from meva.report.claims_page import write_claims
from meva.report.compose import RowComposer, RowIssue, RunPlan
from meva.report.figure_arrays import requested_arrays
from meva.report.figures import FigureOutcome, array_requests, build_figure
from meva.report.index import write_error_page, write_index
from meva.report.ledger import LEDGER_DIR, Ledger
from meva.report.results import RunResult, lookup
from meva.report.runner import group_plans, missing_plans, run_groups, run_in_process
from meva.report.specs import (
    CLAIMS_FILE,
    FIGURES_FILE,
    FigureSpec,
    RowSpec,
    SpecError,
    TableSpec,
    corpus_variants,
    load_figure_specs,
    load_table_spec,
    table_spec_paths,
)
from meva.report.tables import Table, TableContext, build_table, write_table
from meva.report.verdicts import ClaimVerdict, judge_claims

__all__ = ["ReportSettings", "ReportSummary", "generate", "plan_every_row", "settings_out"]

log = logging.getLogger(__name__)

Runs = dict[str, list[RunResult | RowIssue]]


@dataclass(frozen=True)
class ReportSettings:
    """What to build (see ``python src/report.py --help``).

    ``seeds``: ``"first"`` (each spec's first seed: the quickstart budget), ``"all"`` (every seed
    a spec lists) or explicit seeds for every table. ``overrides`` go to every row (and appear in
    every command); ``launcher`` (``hydra/...`` overrides) only to the multiruns of
    ``run_missing``. ``tables`` / ``figures``: names to build (None: all; empty: none);
    ``rows``: row ids ``run_missing`` may run (None: all; tables always show every row).
    ``claims``: ``"auto"`` (every claim when every table is built, else none), ``"all"``, or
    claim ids (empty: none); the tables a chosen claim reads are built with the others.
    ``rerun_stale``: recompute every done run whose ledger record is stale (``force_stale``).
    ``source_dir``: the ``src/`` staleness is judged against (None: this checkout's).
    """

    root: Path
    experiment: str = "quickstart"
    seeds: str | tuple[int, ...] = "first"
    overrides: tuple[str, ...] = ()
    launcher: tuple[str, ...] = ()
    run_missing: bool = False
    rerun_stale: bool = False
    in_process: bool = False
    tables: tuple[str, ...] | None = None
    rows: tuple[str, ...] | None = None
    figures: tuple[str, ...] | None = None
    claims: str | tuple[str, ...] = "auto"
    specs_dir: Path | None = None
    out_dir: Path | None = None
    command: str = "python src/report.py"
    source_dir: Path | None = None


@dataclass(frozen=True)
class ReportSummary:
    """What :func:`generate` wrote and what went wrong."""

    tables: tuple[Table, ...]
    figures: tuple[FigureOutcome, ...]
    spec_errors: tuple[str, ...]
    run_errors: tuple[str, ...] = ()
    run_seconds: float = 0.0
    written: tuple[Path, ...] = field(default_factory=tuple)
    claims: tuple[ClaimVerdict, ...] = ()

    @property
    def ok(self) -> bool:
        """No spec error or problem, and every run this invocation started finished."""
        problems = any(t.problems for t in self.tables)
        return not (self.spec_errors or problems or self.run_errors)


def _seeds(spec_seeds: Sequence[int], choice: str | tuple[int, ...]) -> tuple[int, ...]:
    if choice == "first":
        return tuple(spec_seeds[:1])
    if choice == "all":
        return tuple(spec_seeds)
    return tuple(choice)


def _select(names: Sequence[str], wanted: tuple[str, ...] | None, what: str) -> set[str]:
    if wanted is None:
        return set(names)
    unknown = sorted(set(wanted) - set(names))
    if unknown:
        raise ValueError(f"{what}={','.join(wanted)}: unknown {unknown}; known: {sorted(names)}")
    return set(wanted)


def _read_specs(paths: Sequence[Path]) -> dict[str, TableSpec | str]:
    """Every table spec by name, or the reason it cannot be read; each spec's corpus variants
    (``corpora``) follow it under their own names."""
    specs: dict[str, TableSpec | str] = {}
    files = {p.stem for p in paths}
    for path in paths:
        try:
            spec = load_table_spec(path)
        except SpecError as error:
            specs[path.stem] = str(error)
            continue
        specs[path.stem] = spec
        for variant in corpus_variants(spec):
            if variant.name in files:
                specs[path.stem] = (f"{path.name}: corpus variant '{variant.variant}' is named "
                                    f"{variant.name!r}, as another spec file is")  # fmt: skip
                break
            specs[variant.name] = variant
    return specs


def _load_claims(
    settings: ReportSettings, specs_dir: Path, specs: dict[str, TableSpec | str]
) -> tuple[list[Claim], list[str]]:
    """The claims to judge (see :class:`ReportSettings`) and the claims file's error, if any."""
    choice = settings.claims
    if choice == () or (choice == "auto" and settings.tables is not None):
        return [], []
    path = specs_dir / CLAIMS_FILE
    if not path.is_file():
        if choice == "auto":
            return [], []
        raise FileNotFoundError(f"{path}: no claims file to judge claims={choice!r} from")
    try:
        claims = list(load_claims(path, specs))
    except SpecError as error:
        write_error_page(settings_out(settings), path, str(error), settings.command)
        return [], [str(error)]
    if isinstance(choice, tuple):
        chosen = _select([c.id for c in claims], choice, "claims")
        claims = [c for c in claims if c.id in chosen]
    return claims, []


def _load_tables(
    settings: ReportSettings, specs_dir: Path, specs: dict[str, TableSpec | str],
    claims: Sequence[Claim],
) -> tuple[list[TableSpec], list[str]]:  # fmt: skip
    """The chosen tables' specs (those ``tables=`` names, with their corpus variants, and
    those the claims read)."""
    chosen = _select(list(specs), settings.tables, "tables")
    chosen |= {n for n, s in specs.items() if isinstance(s, TableSpec) and s.base in chosen}
    chosen |= {t for claim in claims for t in claim.tables}
    loaded, errors = [], []
    for name, spec in specs.items():
        if name not in chosen:
            continue
        if isinstance(spec, TableSpec):
            loaded.append(spec)
        else:
            errors.append(spec)
            write_error_page(settings_out(settings), specs_dir / f"{name}.yaml", spec,
                             settings.command)  # fmt: skip
    return loaded, errors


def _load_figures(settings: ReportSettings, specs_dir: Path) -> tuple[list[FigureSpec], list[str]]:
    path = specs_dir / FIGURES_FILE
    if settings.figures == () or not path.is_file():
        return [], []
    try:
        specs = load_figure_specs(path)
    except SpecError as error:
        return [], [str(error)]
    chosen = _select([f.id for f in specs], settings.figures, "figures")
    problems = [str(p) for f in specs if f.id in chosen for p in f.problems]
    return [f for f in specs if f.id in chosen], problems


def settings_out(settings: ReportSettings) -> Path:
    """The folder the report writes (``<root>/reports`` by default)."""
    return Path(settings.out_dir or Path(settings.root) / "reports")


def _plan_table(spec: TableSpec, composer: RowComposer, seeds: tuple[int, ...]) -> dict:
    planned: dict[str, list[RunPlan | RowIssue]] = {}
    for row in spec.rows:
        if row.reported_only:
            continue
        where = f"{spec.path.name}, row '{row.id}'"
        if row.released:  # one run: a released checkpoint has no training seed
            planned[row.id] = [_released_row(composer, spec.stage, row, seeds[0], where)]
            continue
        planned[row.id] = [composer.plan(spec.stage, row.id, row.overrides, s, where)
                           for s in seeds]  # fmt: skip
    return planned


def _released_row(
    composer: RowComposer, stage: str, row: RowSpec, seed: int, where: str
) -> RunPlan | RowIssue:
    """A released row's one plan; ``no data`` where the report's video is not a real database
    (the released models read the ResNet-50 features of real frames), said before the file is
    looked for."""
    base = composer.config(stage, row.overrides, where)
    video = None if isinstance(base, str) else str(base.video.name)
    if video is not None and video not in REAL_VIDEO_SOURCES:
        why = (f"video={video}: a released model reads the ResNet-50 features of real video; "
               "build the report with video=vibe_db body=smpl")  # fmt: skip
        return RowIssue(row.id, seed, f"{where}: {why}", absent=why)
    return composer.plan(stage, row.id, row.overrides, seed, where)


def _plan_figure(spec: FigureSpec, composer: RowComposer) -> list[RunPlan | RowIssue]:
    where = f"{spec.path.name}, figure '{spec.id}'"
    return [composer.plan("eval", row.id, row.overrides, spec.seed, f"{where}, row '{row.id}'")
            for row in spec.rows]  # fmt: skip


def _lookup_all(
    planned: Sequence[RunPlan | RowIssue], ledger: Ledger | None = None
) -> list[RunResult | RowIssue]:
    return [lookup(p, ledger) if isinstance(p, RunPlan) else p for p in planned]


def _figure_requests(
    specs_dir: Path, composer: RowComposer, planned: dict[str, list[RunPlan | RowIssue]]
) -> tuple[str, ...]:
    """``ledger_arrays`` for every figure of ``figures.yaml``, chosen or not (a table's run that
    a figure draws records its arrays even in a build without figures); ``planned``: the
    chosen figures' plans."""
    path = specs_dir / FIGURES_FILE
    try:
        specs = load_figure_specs(path) if path.is_file() else []
    except SpecError:
        return ()  # the error is reported when the figures are built
    requests: dict[str, None] = {}
    for spec in specs:
        plans = planned.get(spec.id) or _plan_figure(spec, composer)
        requests.update(dict.fromkeys(array_requests(spec, plans)))
    return tuple(requests)


def _lacking_arrays(results: Sequence[RunResult], requests: Sequence[str]) -> list[RunPlan]:
    """The done runs read from a ledger record without the figure arrays ``requests`` ask of
    them (their run was no figure's then), once per key: run again, they record them."""
    chosen: dict[str, RunPlan] = {}
    for result in results:
        record = result.record
        if not result.done or record is None or result.plan.stage != "eval":
            continue
        wanted = requested_arrays(requests, result.plan.key)
        if any(not record.holds_arrays(n, t) for n, sets in wanted.items() for t in sets):
            chosen.setdefault(result.plan.key, result.plan)
    return list(chosen.values())


def _override(key: str, value: object) -> str:
    """``key=value`` for a multirun's command line (booleans lower case, lists ``[a,b]``)."""
    if isinstance(value, bool):
        return f"{key}={str(value).lower()}"
    if isinstance(value, list | tuple):
        return f"{key}=[{','.join(map(str, value))}]"
    return f"{key}={value}"


def _stale_plans(results: Sequence[RunResult]) -> list[RunPlan]:
    """The done runs whose ledger records are stale, once per key."""
    chosen: dict[str, RunPlan] = {}
    for result in results:
        if result.done and result.stale:
            chosen.setdefault(result.plan.key, result.plan)
    return list(chosen.values())


def _start(settings: ReportSettings, plans: Sequence[RunPlan], extra: dict[str, object],
           what: str) -> list[str]:  # fmt: skip
    """Run ``plans`` with the config overrides ``extra``; returns the errors."""
    if settings.in_process:
        return [f"{k}: {e}" for k, e in run_in_process(plans, extra).items() if e]
    groups = group_plans(plans)
    log.info("%s: %d runs in %d multirun(s)", what, len(plans), len(groups))
    words = tuple(_override(k, v) for k, v in extra.items())
    outcomes = run_groups(groups, settings.root, (*settings.launcher, *words))
    return [f"`{o.group.command}` exited with {o.returncode}" for o in outcomes
            if o.returncode != 0]  # fmt: skip


def _run(
    settings: ReportSettings, results: Sequence[RunResult], ledger_dir: Path,
    requests: Sequence[str] = (),
) -> tuple[list[str], float]:  # fmt: skip
    """Run the missing plans (``run_missing``: also the figures' runs whose records lack the
    arrays ``requests`` ask of them) and recompute the stale ones (``rerun_stale``), restricted
    to ``settings.rows``, each recording itself in ``ledger_dir`` (with the figure arrays
    ``requests`` ask of it); returns errors and seconds."""
    wanted = [r for r in results if settings.rows is None or r.plan.row_id in settings.rows]
    missing = missing_plans(wanted) if settings.run_missing else []
    if settings.run_missing:
        keys = {p.key for p in missing}
        missing += [p for p in _lacking_arrays(wanted, requests) if p.key not in keys]
    stale = _stale_plans(wanted) if settings.rerun_stale else []
    if not missing and not stale:
        log.info("run_missing / rerun_stale: nothing to run")
        return [], 0.0
    started = time.perf_counter()
    record: dict[str, object] = {"ledger_dir": str(Path(ledger_dir).resolve())}
    if requests:
        record["ledger_arrays"] = list(requests)
    errors = _start(settings, missing, record, "run_missing") if missing else []
    if stale:
        errors += _start(settings, stale, {**record, "force_stale": True}, "rerun_stale")
    seconds = time.perf_counter() - started
    log.info("%d runs took %.1f min", len(missing) + len(stale), seconds / 60)
    return errors, seconds


def _relative(path: Path, root: Path) -> str:
    path = Path(path)
    return path.relative_to(root).as_posix() if path.is_relative_to(root) else str(path)


def _context(settings: ReportSettings, runs: Runs, runs_dir: str) -> TableContext:
    results = [r for entries in runs.values() for r in entries if isinstance(r, RunResult)]
    commands = tuple(g.command for g in group_plans(missing_plans(results)))
    return TableContext(settings.experiment, settings.overrides, runs_dir, settings.command,
                        commands)  # fmt: skip


def _corpus(planned: Sequence[RunPlan | RowIssue]) -> str:
    """The data the claims are judged on, as the rows' plans name it (one label per corpus)."""
    labels = sorted({p.corpus for p in planned if isinstance(p, RunPlan)})
    return "; ".join(labels) or "no row planned"


def _judge(
    claims: Sequence[Claim], tables: Sequence[Table], planned: dict
) -> tuple[ClaimVerdict, ...]:
    """Every claim on the experiment's own data, then on each corpus variant that has all of the
    claim's tables (each table replaced by its variant ``<table>_<id>``)."""
    by_name = {t.spec.name: t for t in tables}
    variants = dict.fromkeys(t.spec.variant for t in tables if t.spec.variant)
    verdicts: list[ClaimVerdict] = []
    for claim in claims:
        plans = [p for n in claim.tables for ps in planned.get(n, {}).values() for p in ps]
        verdicts += judge_claims([claim], by_name, _corpus(plans))
        for variant in variants:
            names = {n: f"{n}_{variant}" for n in claim.tables}
            if not all(name in by_name for name in names.values()):
                continue  # this corpus lacks a variant of one of the claim's tables
            plans = [p for v in names.values() for ps in planned[v].values() for p in ps]
            built = {n: by_name[v] for n, v in names.items()}
            verdicts += judge_claims([claim], built, f"{variant}: {_corpus(plans)}")
    return tuple(verdicts)


def _table_facts(spec: TableSpec, runs: Runs) -> dict[str, dict[str, str]]:
    facts: dict[str, dict[str, str]] = {}
    for row_id, entries in runs.items():
        plans = [e.plan for e in entries if isinstance(e, RunResult)]
        facts[row_id] = {
            header: ", ".join(sorted({str(p.config_value(path)) for p in plans}))
            for header, path in spec.config_columns.items()
        }
    return facts


def plan_every_row(settings: ReportSettings) -> list[RunPlan]:
    """The plan of every row of every readable table spec and figure, at ``settings.seeds``
    (nothing written; rows that cannot be planned are left out)."""
    root = Path(settings.root).resolve()
    specs_dir = Path(settings.specs_dir or root / "ablations")
    composer = RowComposer(root, settings.experiment, settings.overrides)
    specs = [s for s in _read_specs(table_spec_paths(specs_dir)).values()
             if isinstance(s, TableSpec)]  # fmt: skip
    plans = [p for s in specs for ps in _plan_table(s, composer, _seeds(s.seeds, settings.seeds))
             .values() for p in ps]  # fmt: skip
    if (specs_dir / FIGURES_FILE).is_file():
        try:
            figures = load_figure_specs(specs_dir / FIGURES_FILE)
        except SpecError:
            figures = []
        plans += [p for f in figures for p in _plan_figure(f, composer)]
    return [p for p in plans if isinstance(p, RunPlan)]


def _build_order(
    table_specs: Sequence[TableSpec], planned: dict[str, dict[str, list[RunPlan | RowIssue]]],
    figure_plans: dict[str, list[RunPlan | RowIssue]],
) -> list[RunPlan | RowIssue]:  # fmt: skip
    """Every plan in the order ``run_missing`` runs them: the tables on the experiment's own
    data, the figures (which run on it too), then the corpus variants' tables, so a build cut
    short has completed whole corpora before it starts on the next one."""
    own = [s for s in table_specs if s.variant is None]
    variants = [s for s in table_specs if s.variant is not None]
    every = [p for s in own for ps in planned[s.name].values() for p in ps]
    every += [p for ps in figure_plans.values() for p in ps]
    every += [p for s in variants for ps in planned[s.name].values() for p in ps]
    return every


def generate(settings: ReportSettings) -> ReportSummary:
    """Build (and with ``run_missing`` / ``rerun_stale``, first complete or recompute) the tables
    and figures; write them."""
    root = Path(settings.root).resolve()
    specs_dir = Path(settings.specs_dir or root / "ablations")
    out_dir = settings_out(settings)
    ledger_dir = out_dir / LEDGER_DIR
    ledger = Ledger(ledger_dir, settings.source_dir)
    composer = RowComposer(root, settings.experiment, settings.overrides)
    specs = _read_specs(table_spec_paths(specs_dir))
    claims, spec_errors = _load_claims(settings, specs_dir, specs)
    table_specs, table_errors = _load_tables(settings, specs_dir, specs, claims)
    spec_errors += table_errors
    figure_specs, figure_errors = _load_figures(settings, specs_dir)
    spec_errors += figure_errors
    planned = {s.name: _plan_table(s, composer, _seeds(s.seeds, settings.seeds))
               for s in table_specs}  # fmt: skip
    figure_plans = {f.id: _plan_figure(f, composer) for f in figure_specs}
    every = _build_order(table_specs, planned, figure_plans)
    run_errors: list[str] = []
    run_seconds = 0.0
    if settings.run_missing or settings.rerun_stale:
        found = [r for r in _lookup_all(every, ledger) if isinstance(r, RunResult)]
        requests = _figure_requests(specs_dir, composer, figure_plans)
        run_errors, run_seconds = _run(settings, found, ledger_dir, requests)
        ledger = Ledger(ledger_dir, settings.source_dir)  # the runs' new records
    runs_dir = next((_relative(p.runs_dir, root) for p in every if isinstance(p, RunPlan)), "?")
    tables, written = [], []
    for spec in table_specs:
        runs = {row_id: _lookup_all(ps, ledger) for row_id, ps in planned[spec.name].items()}
        table = build_table(spec, runs, _table_facts(spec, runs))
        written += write_table(table, _context(settings, runs, runs_dir), out_dir)
        tables.append(table)
        for problem in table.problems:
            log.warning("%s: %s", spec.name, problem)
    verdicts: tuple[ClaimVerdict, ...] = ()
    if claims:
        verdicts = _judge(claims, tables, planned)
        context = TableContext(settings.experiment, settings.overrides, runs_dir,
                               settings.command)  # fmt: skip
        written += write_claims(verdicts, context, out_dir)
    figures = [build_figure(f, _lookup_all(figure_plans[f.id], ledger), out_dir)
               for f in figure_specs]  # fmt: skip
    for outcome in figures:
        if not outcome.available:
            log.warning("figure %s not available: %s", outcome.spec.id, outcome.reason)
    if settings.tables is None and settings.figures is None:
        seeds = (
            settings.seeds
            if isinstance(settings.seeds, str)
            else ",".join(map(str, settings.seeds))
        )
        written.append(write_index(out_dir, tables, figures, spec_errors, runs_dir,
                                   f"experiment={settings.experiment}, seeds={seeds}",
                                   settings.command, verdicts))  # fmt: skip
    return ReportSummary(tuple(tables), tuple(figures), tuple(spec_errors), tuple(run_errors),
                         run_seconds, tuple(written), verdicts)  # fmt: skip
