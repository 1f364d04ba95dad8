"""The findings: the paper's claims as this suite finds them, one sentence per claim and corpus.

``reports/README.md`` carries them as its "Findings" section (:func:`findings_lines`), written
from the same verdicts as ``reports/claims.md`` (:mod:`meva.report.verdicts`), so the two never
disagree. Each sentence (:func:`finding_sentence`) gives the claim's ``statement``, the corpus,
the verdict and, per part, the quantity's mean with its 95 % interval and n exactly as the
verdict computed them (the claims page's numbers, at its decimals), plus the part's note on the
stale runs it pairs (:attr:`~meva.report.verdicts.PartVerdict.stale_note`). Deterministic:
claims in ``claims.yaml`` order, corpora in the order they were judged, no clock, no path.
"""

from __future__ import annotations

from collections.abc import Sequence

from meva.report.claims_page import CLAIMS_PAGE, quantity_text
from meva.report.tables import format_number
from meva.report.verdicts import ClaimVerdict, PartVerdict

__all__ = ["finding_sentence", "findings_lines", "part_finding"]


def part_finding(part: PartVerdict) -> str:
    """One part as the findings say it: where, the quantity, its value, interval, n, verdict."""
    head = f"{part.where} `{quantity_text(part)}`"
    if part.verdict == "not run":
        return f"{head} not run ({part.reason})"
    claimed = f"claimed {part.part.claimed(part.unit)}: {part.verdict}"
    if part.mean is None:  # a relative part with a value <= 0: no quantity
        return f"{head} has no value ({part.reason}; {claimed})"
    value = f"{format_number(part.mean, part.decimals)} {part.unit}"
    if part.interval is None:
        spread = "one seed, no interval"
    else:
        low, high = (format_number(v, part.decimals) for v in part.interval)
        spread = f"95 % interval [{low}, {high}]"
    return f"{head} = {value}, {spread}, n = {part.n} of {part.n_requested} ({claimed})"


def finding_sentence(verdict: ClaimVerdict) -> str:
    """The claim on one corpus in one sentence (a Markdown list item)."""
    statement = verdict.claim.statement.rstrip(".")
    parts = "; ".join(part_finding(p) for p in verdict.parts)
    stale = list(dict.fromkeys(p.stale_note for p in verdict.parts if p.stale))
    notes = "".join(f"; {note}" for note in stale)
    return (f"- “{statement}” (`{verdict.claim.id}`) on `{verdict.corpus}`: "
            f"**{verdict.verdict}**, with {parts}{notes}.")  # fmt: skip


def findings_lines(verdicts: Sequence[ClaimVerdict]) -> list[str]:
    """The index's "Findings" section (nothing when no claim was judged)."""
    if not verdicts:
        return []
    lines = [
        "## Findings",
        "",
        "The paper's claims as this suite finds them, one sentence per claim and corpus: the "
        "claim, its verdict, and per part the paired per-seed quantity's mean, its 95 % "
        "Student t interval and n (seeds paired of seeds requested). The rule, the paper's "
        f"values and every reason are on [{CLAIMS_PAGE}.md]({CLAIMS_PAGE}.md).",
        "",
        *(finding_sentence(v) for v in verdicts),
        "",
    ]
    if any(v.stale for v in verdicts):
        lines += [
            "A claim that reads stale runs (their source changed since they ran) says which; "
            "`python src/report.py rerun_stale=true` recomputes them.",
            "",
        ]
    return lines
