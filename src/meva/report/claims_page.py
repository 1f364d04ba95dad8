"""``reports/claims.md`` and ``claims.csv``: every claim's verdict per corpus, with its parts.

The page states the rule (:data:`~meva.report.verdicts.RULE`) once, then gives a summary line per
claim and corpus, then per claim its parts: the claimed inequality, the paper's values and its
quantity (from the table specs' paper numbers), ours (mean ± sample std over the done seeds, n),
the paired quantity's mean with its 95 % interval, n paired of requested, and the verdict. The CSV
has one line per claim × corpus × part with every number at full precision, the per-seed
quantities and the keys of the artifacts they come from. Like the tables, both are deterministic.
"""

from __future__ import annotations

import csv
import io
from collections import Counter
from collections.abc import Sequence
from pathlib import Path

from meva.report.tables import (
    TableContext,
    escape_cell,
    format_number,
    full_precision,
    write_page,
)
from meva.report.verdicts import RULE, VERDICTS, ClaimVerdict, PartVerdict

__all__ = ["CLAIMS_PAGE", "quantity_text", "render_claims_csv", "render_claims_markdown",
           "verdict_counts", "write_claims"]  # fmt: skip

CLAIMS_PAGE = "claims"
CSV_FIELDS = ("claim", "corpus", "claim_verdict", "part", "table", "dataset", "metric", "rows",
              "quantity", "unit", "claimed", "paper_values", "paper", "ours_means", "ours_stds",
              "ours_n", "seeds", "quantities", "mean", "ci_low", "ci_high", "n", "n_requested",
              "verdict", "reason", "keys")  # fmt: skip


def verdict_counts(verdicts: Sequence[ClaimVerdict]) -> str:
    """``holds 3, fails 1, ...`` over ``verdicts`` (in the order of :data:`VERDICTS`)."""
    counts = Counter(v.verdict for v in verdicts)
    return ", ".join(f"{v} {counts[v]}" for v in VERDICTS if counts[v]) or "no claim"


def quantity_text(part: PartVerdict) -> str:
    """The part's quantity in words, by row ids: ``meva − vibe`` or ``meva / vibe − 1``."""

    def effect(a: str, b: str) -> str:
        return f"{a} − {b}" if part.part.scale == "absolute" else f"{a} / {b} − 1"

    p = part.part
    if p.minus is None:
        return effect(p.row, p.than)
    return f"({effect(p.row, p.than)}) − ({effect(*p.minus)})"


def _mean_std(mean: float | None, std: float | None, decimals: int) -> str:
    if mean is None:
        return "–"
    return format_number(mean, decimals) + (
        f" ± {format_number(std, decimals)}" if std is not None else ""
    )


def _paper_text(part: PartVerdict, decimals: int) -> str:
    values = [r.paper for r in part.rows]
    if any(v is None for v in values):
        return "–"
    pairs = [values[i : i + 2] for i in range(0, len(values), 2)]
    text = "; ".join(" vs ".join(format_number(v, decimals) for v in pair) for pair in pairs)
    return f"{text}: {format_number(part.paper, part.decimals)}" if part.paper is not None else text


def _ours_text(part: PartVerdict, decimals: int) -> str:
    texts = [_mean_std(r.mean, r.std, decimals) for r in part.rows]
    pairs = [texts[i : i + 2] for i in range(0, len(texts), 2)]
    return "; ".join(" vs ".join(pair) for pair in pairs)


def _interval_text(part: PartVerdict) -> str:
    if part.mean is None:
        return part.verdict if part.verdict == "not run" else "–"
    mean = format_number(part.mean, part.decimals)
    if part.interval is None:
        return f"{mean} (no interval)"
    low, high = (format_number(v, part.decimals) for v in part.interval)
    return f"{mean} [{low}, {high}]"


def _summary_lines(verdicts: Sequence[ClaimVerdict]) -> list[str]:
    lines = ["| claim | statement | where in the paper | corpus | n | verdict |",
             "|---|---|---|---|---|---|"]  # fmt: skip
    for v in verdicts:
        stale = f" ({len(v.stale)} stale)" if v.stale else ""
        cells = [f"`{v.claim.id}`", escape_cell(v.claim.statement), escape_cell(v.claim.cite),
                 escape_cell(v.corpus), f"{v.n}/{v.n_requested}",
                 f"**{v.verdict}**{stale}"]  # fmt: skip
        lines.append("| " + " | ".join(cells) + " |")
    return lines


def _claim_lines(claim_id: str, verdicts: Sequence[ClaimVerdict]) -> list[str]:
    first = verdicts[0]
    head = ", ".join(f"{v.verdict} ({v.corpus})" for v in verdicts)
    lines = [f"## `{claim_id}`: {head}", "", f"> {first.claim.statement}", "",
             f"Where in the paper: {first.claim.cite}.", "",
             "| corpus | part | quantity | claimed | paper | ours | mean [95 % interval] | n "
             "| verdict |", "|---|---|---|---|---|---|---|---|---|"]  # fmt: skip
    notes = []
    for v in verdicts:
        for i, part in enumerate(v.parts, 1):
            lines.append(
                f"| {escape_cell(v.corpus)} | {i}. {escape_cell(part.where)} "
                f"| `{quantity_text(part)}` | {part.part.claimed(part.unit)} "
                f"| {_paper_text(part, part.metric_decimals)} "
                f"| {_ours_text(part, part.metric_decimals)} | {_interval_text(part)} "
                f"| {part.n}/{part.n_requested} | {part.verdict} |"
            )
            if part.reason:
                notes.append(f"- Part {i} ({escape_cell(v.corpus)}): {escape_cell(part.reason)}.")
    return [*lines, "", *notes, *([""] if notes else [])]


def _stale_line(verdicts: Sequence[ClaimVerdict]) -> str:
    """Stale runs per claim (a stale run's source changed since it ran)."""
    counts = [f"`{v.claim.id}` ({v.corpus}) {len(v.stale)}" for v in verdicts if v.stale]
    if not counts:
        return "- Stale runs: none (no run read here changed source since it ran)."
    return (f"- Stale runs read, per claim: {', '.join(counts)}; their parts say which, and "
            "`python src/report.py rerun_stale=true` recomputes them.")  # fmt: skip


def render_claims_markdown(verdicts: Sequence[ClaimVerdict], context: TableContext) -> str:
    """The claims page (claims in ``claims.yaml`` order, corpora side by side per claim)."""
    ids = list(dict.fromkeys(v.claim.id for v in verdicts))
    corpora = list(dict.fromkeys(v.corpus for v in verdicts))
    counts = [f"{c}: {verdict_counts([v for v in verdicts if v.corpus == c])}" for c in corpora]
    overrides = " ".join(context.overrides) or "none"
    out = [
        "# Claims of the paper, judged on our runs",
        "",
        "Each claim the paper makes, as data in `ablations/claims.yaml`: a comparison of table "
        "rows on one metric, with a direction and, where the paper states one, a size. Ours are "
        "the runs of the tables in this folder (their pages list every key); the paper's values "
        "are the table specs' paper numbers. See docs/report.md.",
        "",
        f"**The rule.** {RULE}",
        "",
        *_summary_lines(verdicts),
        "",
        *(f"- Verdicts, {c}." for c in counts),
        _stale_line(verdicts),
        "- Quantities name rows by id (see the tables' pages for their labels); relative ones "
        "are in % of the second row. n = seeds paired / seeds requested.",
        f"- Size preset: `experiment={context.experiment}`; report overrides: {overrides}; "
        f"run store `{context.runs_dir}`.",
        "",
    ]
    for claim_id in ids:
        out += _claim_lines(claim_id, [v for v in verdicts if v.claim.id == claim_id])
    out += [f"Generated by `{context.command}` from `ablations/claims.yaml`.", ""]
    return "\n".join(out)


def _joined(values: Sequence[object]) -> str:
    return ";".join(
        full_precision(v) if isinstance(v, float) or v is None else str(v) for v in values
    )


def render_claims_csv(verdicts: Sequence[ClaimVerdict]) -> str:
    """One line per claim × corpus × part, every number at full precision."""
    stream = io.StringIO()
    writer = csv.DictWriter(stream, fieldnames=CSV_FIELDS, lineterminator="\n")
    writer.writeheader()
    for v in verdicts:
        for i, part in enumerate(v.parts, 1):
            low, high = part.interval or (None, None)
            writer.writerow({
                "claim": v.claim.id, "corpus": v.corpus, "claim_verdict": v.verdict, "part": i,
                "table": part.part.table, "dataset": part.part.dataset,
                "metric": part.part.metric, "rows": ";".join(part.part.rows),
                "quantity": quantity_text(part), "unit": part.unit,
                "claimed": part.part.claimed(part.unit),
                "paper_values": _joined([r.paper for r in part.rows]),
                "paper": full_precision(part.paper),
                "ours_means": _joined([r.mean for r in part.rows]),
                "ours_stds": _joined([r.std for r in part.rows]),
                "ours_n": _joined([r.n for r in part.rows]),
                "seeds": _joined(part.seeds), "quantities": _joined(part.quantities),
                "mean": full_precision(part.mean), "ci_low": full_precision(low),
                "ci_high": full_precision(high),
                "n": part.n, "n_requested": part.n_requested, "verdict": part.verdict,
                "reason": part.reason, "keys": ";".join(part.keys),
            })  # fmt: skip
    return stream.getvalue()


def write_claims(verdicts: Sequence[ClaimVerdict], context: TableContext,
                 out_dir: Path) -> tuple[Path, Path]:  # fmt: skip
    """Write ``<out_dir>/claims.md`` and ``.csv``; returns both paths."""
    markdown = render_claims_markdown(verdicts, context)
    return write_page(out_dir, CLAIMS_PAGE, markdown, render_claims_csv(verdicts))
