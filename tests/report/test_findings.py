"""The findings: one sentence per claim and corpus, from the verdicts the claims page uses.

Table 4 is built empty and its cells are then given chosen per-seed values (no training, no
store), the claims are judged by :mod:`meva.report.verdicts`, and the sentences must say the
verdict, the mean, the 95 % interval and n that rule gives — holds, fails, inconclusive at one
seed, not run, stale (all, and mixed with fresh seeds), several parts — and the index must carry
them, in order, the same on every build."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import pytest
from report_fixtures import ABLATIONS

from meva.report.claims import load_claims
from meva.report.findings import finding_sentence, findings_lines
from meva.report.index import write_index
from meva.report.specs import load_table_spec
from meva.report.tables import Table, build_table
from meva.report.verdicts import judge_claims

T4 = "table4_meva_ablation"
SPEC = load_table_spec(ABLATIONS / f"{T4}.yaml")
CORPUS = "motion=synthetic, video=synthetic, body=builtin"
# (MPJPE, PA-MPJPE, ACC-ERR) per seed 0, 1, 2; meva_vae_encoder_code is never run.
NUMBERS = {
    "meva": [(90.0, 55.0, 11.0), (91.0, 54.0, 12.0), (92.0, 56.0, 11.5)],
    "vme_only": [(120.0, 70.0, 30.0), (123.0, 72.0, 31.0), (121.0, 71.0, 29.0)],
    "no_pretrained_vae": [(91.0, 60.0, 5.0), (90.0, 61.0, 6.5), (92.5, 59.0, 5.0)],
}
METRICS = ("mpjpe", "pa_mpjpe", "accel_error")
CLAIMS = """claims:
  - id: mrr_lowers_mpjpe
    statement: MRR lowers MPJPE.
    cite: Table 4 (constructed)
    table: table4_meva_ablation
    dataset: 3dpw
    parts:
      - {metric: mpjpe, row: meva, than: vme_only, direction: lower}
  - id: pretraining_smooths
    statement: The pretrained VAE lowers ACC-ERR.
    cite: Table 4 (constructed)
    table: table4_meva_ablation
    dataset: 3dpw
    parts:
      - {metric: accel_error, row: meva, than: no_pretrained_vae, direction: lower}
  - id: encoder_code_worse
    statement: The encoder's code is worse than MEVA's.
    cite: Table 4 (constructed)
    table: table4_meva_ablation
    dataset: 3dpw
    parts:
      - {metric: mpjpe, row: meva_vae_encoder_code, than: meva, direction: higher}
  - id: mrr_helps_everywhere
    statement: MRR lowers MPJPE and halves ACC-ERR
    cite: Table 4 (constructed)
    table: table4_meva_ablation
    dataset: 3dpw
    parts:
      - {metric: mpjpe, row: meva, than: vme_only, direction: lower}
      - {metric: accel_error, row: meva, than: vme_only, direction: lower, scale: relative,
         size: 80}
"""


def _table(seeds: tuple[int, ...], stale: dict[str, tuple[int, ...]] | None = None) -> Table:
    """Table 4 with NUMBERS at ``seeds`` (``stale``: row → its stale seeds)."""
    empty = build_table(SPEC, {})
    rows = []
    for row in empty.rows:
        if row.spec.id not in NUMBERS:  # as a row never run reads: no value, state 'not run'
            cells = {at: replace(cell, empty="") for at, cell in row.cells.items()}
            rows.append(replace(row, state="not run", cells=cells, n_requested=len(seeds)))
            continue
        cells = {}
        for (dataset, metric), cell in row.cells.items():
            values = tuple(NUMBERS[row.spec.id][s][METRICS.index(metric)] for s in seeds)
            keys = tuple(f"eval-{row.spec.id}-{s}" for s in seeds)
            stale_seeds = (stale or {}).get(row.spec.id, ())
            cells[(dataset, metric)] = replace(cell, values=values, keys=keys, seeds=seeds,
                                               empty="", stale_seeds=stale_seeds)  # fmt: skip
        rows.append(replace(row, state="done", cells=cells, n_done=len(seeds),
                            n_requested=len(seeds)))  # fmt: skip
    return replace(empty, rows=tuple(rows))


@pytest.fixture(scope="module")
def claims(tmp_path_factory):
    path = tmp_path_factory.mktemp("findings") / "claims.yaml"
    path.write_text(CLAIMS)
    return load_claims(path, {T4: SPEC})


def _sentences(claims, table: Table, corpus: str = CORPUS) -> dict[str, str]:
    return {v.claim.id: finding_sentence(v) for v in judge_claims(claims, {T4: table}, corpus)}


def test_three_seeds_give_holds_fails_not_run_and_each_parts_interval(claims) -> None:
    found = _sentences(claims, _table((0, 1, 2)))
    # meva − vme_only per seed: −30, −32, −29; mean −30.3, t(0.975, 2) · s / √3 = 3.79.
    assert found["mrr_lowers_mpjpe"] == (
        f"- “MRR lowers MPJPE” (`mrr_lowers_mpjpe`) on `{CORPUS}`: **holds**, with Table 4 · "
        "3DPW · MPJPE `meva − vme_only` = -30.3 mm, 95 % interval [-34.1, -26.5], n = 3 of 3 "
        "(claimed < 0 mm: holds)."
    )
    # meva − no_pretrained_vae on ACC-ERR: 6.0, 5.5, 6.5; mean 6.0 ± 4.30 · 0.5 / √3 = 1.24.
    assert found["pretraining_smooths"] == (
        f"- “The pretrained VAE lowers ACC-ERR” (`pretraining_smooths`) on `{CORPUS}`: "
        "**fails**, with Table 4 · 3DPW · ACC-ERR `meva − no_pretrained_vae` = 6.0 mm/frame², "
        "95 % interval [4.8, 7.2], n = 3 of 3 (claimed < 0 mm/frame²: fails)."
    )
    assert found["encoder_code_worse"] == (
        f"- “The encoder's code is worse than MEVA's” (`encoder_code_worse`) on `{CORPUS}`: "
        "**not run**, with Table 4 · 3DPW · MPJPE `meva_vae_encoder_code − meva` not run "
        "(row 'meva_vae_encoder_code': not run)."
    )
    # ACC-ERR 100 · (meva / vme_only − 1): −63.33, −61.29, −60.34 %; mean −61.66 ± 3.80:
    # lower, but not by 80 %.
    assert found["mrr_helps_everywhere"] == (
        f"- “MRR lowers MPJPE and halves ACC-ERR” (`mrr_helps_everywhere`) on `{CORPUS}`: "
        "**fails**, with Table 4 · 3DPW · MPJPE `meva − vme_only` = -30.3 mm, 95 % interval "
        "[-34.1, -26.5], n = 3 of 3 (claimed < 0 mm: holds); Table 4 · 3DPW · ACC-ERR "
        "`meva / vme_only − 1` = -61.7 %, 95 % interval [-65.5, -57.9], n = 3 of 3 "
        "(claimed < -80 %: fails)."
    )


def test_one_seed_is_inconclusive_with_no_interval(claims) -> None:
    found = _sentences(claims, _table((0,)))
    assert found["mrr_lowers_mpjpe"] == (
        f"- “MRR lowers MPJPE” (`mrr_lowers_mpjpe`) on `{CORPUS}`: **inconclusive**, with "
        "Table 4 · 3DPW · MPJPE `meva − vme_only` = -30.0 mm, one seed, no interval, "
        "n = 1 of 1 (claimed < 0 mm: inconclusive)."
    )
    assert "**inconclusive**" in found["pretraining_smooths"]  # +6.0 at n = 1: still no verdict


def test_stale_runs_are_said_all_stale_or_mixed_with_fresh_seeds(claims) -> None:
    everything = {"meva": (0, 1, 2), "vme_only": (0, 1, 2), "no_pretrained_vae": (0, 1, 2)}
    verdicts = judge_claims(claims, {T4: _table((0, 1, 2), everything)}, CORPUS)
    sentence = finding_sentence(verdicts[0])
    runs = ", ".join(f"row '{r}' seed {s}" for r in ("meva", "vme_only") for s in (0, 1, 2))
    assert sentence.endswith(
        f"(claimed < 0 mm: holds); every paired run is stale: {runs} (source changed since it ran)."
    )
    assert verdicts[0].parts[0].stale_note in verdicts[0].parts[0].reason  # the claims page's
    # Seed 1 of MEVA stale: both parts pair it, and the claim says so once.
    mixed = _sentences(claims, _table((0, 1, 2), {"meva": (1,)}))
    assert mixed["mrr_helps_everywhere"].endswith(
        "(claimed < -80 %: fails); mixes stale and fresh seeds: row 'meva' seed 1 (source "
        "changed since it ran)."
    )
    assert mixed["mrr_helps_everywhere"].count("mixes stale") == 1
    assert "stale" not in mixed["encoder_code_worse"]  # not run: no seed paired


def test_the_index_carries_the_findings_in_order_and_rebuilds_identically(
    claims, tmp_path: Path
) -> None:
    table = _table((0, 1, 2), {"meva": (1,)})
    verdicts = judge_claims(claims, {T4: table}, CORPUS)
    variant = judge_claims(claims, {T4: _table((0,))}, f"mocap: {CORPUS}")
    judged = tuple(v for pair in zip(verdicts, variant, strict=True) for v in pair)
    pages = []
    for out in (tmp_path / "a", tmp_path / "b"):
        path = write_index(out, [table], [], [], "runs", "experiment=quickstart, seeds=all",
                           "python src/report.py seeds=all", judged)  # fmt: skip
        pages.append(path.read_bytes())
    assert pages[0] == pages[1]
    text = pages[0].decode()
    section = text.split("## Findings\n\n")[1].split("## Figures")[0]
    items = [line for line in section.splitlines() if line.startswith("- ")]
    assert items == [finding_sentence(v) for v in judged]  # claims.yaml order, corpora beside
    assert f"(`mrr_lowers_mpjpe`) on `mocap: {CORPUS}`: **inconclusive**" in items[1]
    assert "[claims.md](claims.md)" in section and "rerun_stale=true" in section
    assert str(tmp_path) not in text
    assert findings_lines(()) == []
    empty = write_index(tmp_path / "c", [table], [], [], "runs", "s", "c").read_text()
    assert "## Findings" not in empty
