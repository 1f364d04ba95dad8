"""The claims: ``ablations/claims.yaml`` loads, covers every table and holds on the paper's own
numbers; a wrong claim is refused naming file, claim, part and key; and the verdict rule (paired
per-seed quantities, a 95 % t interval against the threshold) gives the known answer — holds,
fails, inconclusive, not run — on runs constructed with chosen numbers (no training)."""

from __future__ import annotations

import csv
import io
import math
import re
import statistics
from pathlib import Path

import pytest
import yaml
from report_fixtures import ABLATIONS, ROOT, eval_metrics, make_done, plan_of

from meva.report import ReportSettings, generate
from meva.report.claims import ClaimError, load_claims
from meva.report.specs import load_table_spec, table_spec_paths
from meva.report.tables import build_table
from meva.report.verdicts import RULE, combine, decide, judge_part, t_interval

T_975 = {1: 12.706204736174707, 2: 4.302652729911275}  # Student t quantiles (0.975; 1, 2 dof)
SPECS = {p.stem: load_table_spec(p) for p in table_spec_paths(ABLATIONS)}
SHIPPED = load_claims(ABLATIONS / "claims.yaml", SPECS)


# ----------------------------------------------------------------------------------------------
# The shipped claims


def test_shipped_claims_cover_every_table_and_cite_the_paper() -> None:
    assert [c.id for c in SHIPPED] == [
        "vae_reconstructs_unseen_motion", "meva_smoother_than_vibe", "meva_beats_vibe_3dpw",
        "meva_beats_vibe_mpi_inf_3dhp", "meva_beats_vibe_h36m", "rr_makes_vae_usable",
        "full_augmentation_best", "mrr_helps", "pretrained_vae_helps", "ste_helps",
        "average_filter_helps_vibe_more", "meva_smoother_than_filtered_vibe",
        "long_window_helps_vibe", "meva_beats_vibe_90",
    ]  # fmt: skip
    assert {t for c in SHIPPED for t in c.tables} == set(SPECS)  # every table has a claim
    for claim in SHIPPED:
        assert re.search(r"(Table \d|supp\. Table \d)", claim.cite), claim.id
    sized = next(c for c in SHIPPED if c.id == "meva_smoother_than_vibe").parts
    assert [(p.metric, p.direction, p.scale, p.threshold) for p in sized] == [
        ("accel_error", "lower", "relative", -50.0),
        ("mpjpe", "not_higher", "relative", 2.0),
    ]


def test_every_shipped_claim_holds_on_the_papers_own_numbers() -> None:
    """Each part's quantity on the paper's values (the table specs' numbers, not retyped) is on
    the claimed side: the claims say what the paper's tables say."""
    judged = 0
    for claim in SHIPPED:
        for part in claim.parts:
            verdict = judge_part(part, build_table(SPECS[part.table], {}))
            if "static_oracle" in part.rows:  # our reference row: no paper value
                assert verdict.paper is None
                continue
            assert verdict.paper is not None, (claim.id, part)
            assert part.on_claimed_side(verdict.paper), (claim.id, part, verdict.paper)
            judged += 1
    assert judged == 41  # every part but the two against our static-oracle reference
    smoother = judge_part(SHIPPED[1].parts[0], build_table(SPECS["table2_sota"], {}))
    assert smoother.paper == pytest.approx(100 * (11.6 / 25.4 - 1))  # the paper's −54 %
    filtered = next(c for c in SHIPPED if c.id == "average_filter_helps_vibe_more").parts[2]
    contrast = judge_part(filtered, build_table(SPECS["supp_table1_average_filter"], {}))
    assert contrast.paper == pytest.approx(100 * (13.5 / 25.4 - 1) - 100 * (8.2 / 11.6 - 1))


# ----------------------------------------------------------------------------------------------
# Loading: mistakes are refused with the file, claim, part and key

GOOD = """
claims:
  - id: c
    statement: MEVA beats VME-only.
    cite: Table 4
    table: table4_meva_ablation
    dataset: 3dpw
    parts:
      - {metric: mpjpe, row: meva, than: vme_only, direction: lower}
"""


def _load(tmp_path: Path, text: str):
    path = tmp_path / "claims.yaml"
    path.write_text(text)
    return load_claims(path, SPECS)


def test_a_good_claim_loads(tmp_path: Path) -> None:
    (claim,) = _load(tmp_path, GOOD)
    (part,) = claim.parts
    assert (claim.id, claim.statement, claim.cite) == ("c", "MEVA beats VME-only.", "Table 4")
    assert (part.table, part.dataset, part.metric, part.rows) == (
        "table4_meva_ablation", "3dpw", "mpjpe", ("meva", "vme_only"))  # fmt: skip
    assert (part.threshold, part.below, part.claimed("mm")) == (0.0, True, "< 0 mm")


@pytest.mark.parametrize(
    ("old", "new", "message"),
    [
        ("table: table4_meva_ablation", "table: table9",
         "claims.yaml, claim 'c', part 1: 'table': 'table9' is not a table spec in ablations/"),
        ("row: meva,", "row: mevaa,", "claim 'c', part 1: 'row': 'mevaa' is not a row of "
         "table4_meva_ablation; expected one of ['vme_only', 'no_pretrained_vae', 'meva', "
         "'meva_vae_encoder_code']"),
        ("than: vme_only", "than: vme", "'than': 'vme' is not a row of table4_meva_ablation"),
        ("metric: mpjpe", "metric: pve", "'metric': 'pve' is not a metric of table4_meva_ablation"),
        ("direction: lower", "direction: below", "part 1: 'direction': 'below' is not a direction; "
         "expected one of ['lower', 'higher', 'not_higher', 'not_lower']"),
        ("dataset: 3dpw", "dataset: h36m",
         "'dataset': 'h36m' is not a dataset of table4_meva_ablation"),
        ("direction: lower}", "direction: lower, scale: percent}", "'scale': 'percent' is not a "
         "scale"),
        ("direction: lower}", "direction: lower, sise: 3}", "part 1: unknown key(s) ['sise']"),
        ("direction: lower}", "direction: not_higher}", "direction 'not_higher' needs 'margin'"),
        ("direction: lower}", "direction: not_higher, size: 2}",
         "direction 'not_higher' takes margin, not size"),
        ("direction: lower}", "direction: lower, margin: 2}",
         "direction 'lower' takes size, not margin"),
        ("direction: lower}", "direction: lower, size: -5}", "'size' must be a finite number >= 0"),
        ("than: vme_only", "than: meva", "a row is compared with itself"),
        ("metric: mpjpe", "metrics: []", "'metrics' must be a non-empty list"),
        ("metric: mpjpe", "metric: mpjpe, metrics: [mpjpe]", "give exactly one of 'metric'"),
        ("    statement: MEVA beats VME-only.\n", "",
         "claims.yaml, claim 'c': 'statement' must be a non-empty string"),
        ("  - id: c\n", "  - id: C\n", "'claims' item 0: 'id' must be a lower-case identifier"),
        ("cite: Table 4", "cite: Table 4\n    colour: red", "claim 'c': unknown key(s) ['colour']"),
        ("claims:", "claim:", "claims.yaml: expected exactly one top-level key 'claims'"),
        ("    table: table4_meva_ablation\n", "", "part 1: 'table' is missing"),
        ("row: meva, than: vme_only", "row: meva, than: hmr",
         "'than': 'hmr' is not a row of table4_meva_ablation"),
    ],
)  # fmt: skip
def test_a_wrong_claim_is_refused_naming_file_claim_part_and_key(
    tmp_path: Path, old: str, new: str, message: str
) -> None:
    assert old in GOOD
    with pytest.raises(ClaimError, match=re.escape(message)):
        _load(tmp_path, GOOD.replace(old, new))


def test_rows_that_cannot_be_compared_are_refused(tmp_path: Path) -> None:
    cited = GOOD.replace("table4_meva_ablation", "table2_sota").replace("than: vme_only",
                                                                        "than: hmr")  # fmt: skip
    with pytest.raises(ClaimError, match=re.escape("'than': row 'hmr' of table2_sota is reported "
                                                   "only")):  # fmt: skip
        _load(tmp_path, cited)
    train = GOOD.replace("table4_meva_ablation", "table1_vae_reconstruction").replace(
        "dataset: 3dpw", "dataset: train").replace("row: meva, than: vme_only",
                                                   "row: motion_vae, than: pca")  # fmt: skip
    with pytest.raises(ClaimError, match="dataset 'train' of table1_vae_reconstruction has no "
                                         r"counterpart in the suite \(ours: null\)"):  # fmt: skip
        _load(tmp_path, train)
    with pytest.raises(ClaimError, match=r"claims\.yaml: duplicate claim id\(s\) \['c'\]"):
        _load(tmp_path, GOOD + GOOD.split("claims:\n")[1])
    broken = {**SPECS, "table4_meva_ablation": "table4_meva_ablation.yaml: 'stage' must be ..."}
    path = tmp_path / "claims.yaml"
    path.write_text(GOOD)
    with pytest.raises(ClaimError, match="table 'table4_meva_ablation' cannot be read: "):
        load_claims(path, broken)


# ----------------------------------------------------------------------------------------------
# The rule's three steps


def test_t_interval_is_the_students_t_interval_of_the_mean() -> None:
    low, high = t_interval([1.0, 2.0, 3.0])
    assert (low, high) == pytest.approx((2 - T_975[2] / math.sqrt(3), 2 + T_975[2] / math.sqrt(3)))
    low, high = t_interval([-30.0, -32.0])
    assert (low, high) == pytest.approx((-31 - T_975[1], -31 + T_975[1]))
    with pytest.raises(ValueError, match="at least 2 values"):
        t_interval([1.0])


def test_decide_against_the_threshold_on_either_side() -> None:
    assert decide((-3.0, -1.0), 0.0, below=True) == "holds"
    assert decide((1.0, 3.0), 0.0, below=True) == "fails"
    assert decide((-1.0, 1.0), 0.0, below=True) == "inconclusive"
    assert decide((-1.0, 0.0), 0.0, below=True) == "inconclusive"  # touching is not excluding
    assert decide((-60.0, -55.0), -50.0, below=True) == "holds"  # "at least 50 % below"
    assert decide((-45.0, -40.0), -50.0, below=True) == "fails"  # below, but not by 50 %
    assert decide((-55.0, -45.0), -50.0, below=True) == "inconclusive"
    assert decide((1.0, 3.0), 0.0, below=False) == "holds"
    assert decide((-3.0, -1.0), 0.0, below=False) == "fails"
    assert decide(None, 0.0, below=True) == "inconclusive"  # one seed: no interval


def test_combine_parts_into_the_claims_verdict() -> None:
    assert combine(["holds", "holds"]) == "holds"
    assert combine(["holds", "inconclusive"]) == "inconclusive"
    assert combine(["holds", "fails", "inconclusive"]) == "fails"
    assert combine(["fails", "not run"]) == "not run"  # missing rows: never a verdict


# ----------------------------------------------------------------------------------------------
# The constructed case: chosen numbers per (row, seed), so every verdict is known in advance

# (MPJPE, PA-MPJPE, ACC-ERR) on the wild test set; supp. Table 3's rows read the same artifacts
# (meva = meva, no_mrr = vme_only: the same overrides); no_ste is never run.
NUMBERS = {
    "meva": [(90.0, 55.0, 11.0), (91.0, 54.0, 12.0), (92.0, 56.0, 11.5)],
    "vme_only": [(120.0, 70.0, 30.0), (123.0, 72.0, 31.0), (121.0, 71.0, 29.0)],
    "no_pretrained_vae": [(91.0, 60.0, 5.0), (90.0, 61.0, 6.5), (92.5, 59.0, 5.0)],
}
OVERRIDES = {"meva": [], "vme_only": ["+ablation=vme_only"],
             "no_pretrained_vae": ["+ablation=no_pretrained_vae"]}  # fmt: skip
T4, S3 = "table4_meva_ablation", "supp_table3_components"
PART = {  # one part each, as claims.yaml writes it
    "hold": f"{{table: {T4}, metric: mpjpe, row: meva, than: vme_only, direction: lower}}",
    "fail": f"{{table: {T4}, metric: accel_error, row: meva, than: no_pretrained_vae, "
            "direction: lower}",
    "open": f"{{table: {T4}, metric: mpjpe, row: meva, than: no_pretrained_vae, "
            "direction: lower}",
    "missing": f"{{table: {S3}, metric: mpjpe, row: meva, than: no_ste, direction: lower}}",
    "half": f"{{table: {T4}, metric: accel_error, row: meva, than: vme_only, direction: lower, "
            "scale: relative, size: 50}",
    "most": f"{{table: {T4}, metric: accel_error, row: meva, than: vme_only, direction: lower, "
            "scale: relative, size: 80}",
    "equal": f"{{table: {T4}, metric: mpjpe, row: meva, than: no_pretrained_vae, "
             "direction: not_higher, scale: relative, margin: 5}",
    "mrr": f"{{table: {S3}, metrics: [mpjpe, pa_mpjpe, accel_error], row: meva, than: no_mrr, "
           "direction: lower}",
}  # fmt: skip
CLAIMS = {  # claim id → (its parts, the verdict it must get at seeds 0, 1, 2)
    "must_hold": (["hold"], "holds"),
    "must_fail": (["fail"], "fails"),
    "must_be_open": (["open"], "inconclusive"),
    "never_run": (["missing"], "not run"),
    "at_least_half_lower": (["half"], "holds"),
    "at_least_80_percent_lower": (["most"], "fails"),  # −62 % is lower, but not by 80 %
    "equal_or_better": (["equal"], "holds"),
    "one_part_fails": (["hold", "fail"], "fails"),
    "one_part_open": (["hold", "open"], "inconclusive"),
    "one_part_missing": (["fail", "missing"], "not run"),
    "read_from_another_table": (["mrr"], "holds"),
}


def _claims_yaml() -> str:
    lines = ["claims:"]
    for claim_id, (parts, _) in CLAIMS.items():
        lines += [f"  - id: {claim_id}", f"    statement: constructed claim {claim_id}.",
                  "    cite: Table 4 (constructed)", "    dataset: 3dpw", "    parts:",
                  *(f"      - {PART[p]}" for p in parts)]  # fmt: skip
    return "\n".join(lines) + "\n"


def _specs_dir(tmp_path: Path) -> Path:
    specs = tmp_path / "ablations"
    specs.mkdir(exist_ok=True)
    for name in (T4, S3):  # without their real-motion variants (no data under tmp_path)
        spec = yaml.safe_load((ABLATIONS / f"{name}.yaml").read_text())
        spec.pop("corpora", None)
        (specs / f"{name}.yaml").write_text(yaml.safe_dump(spec, allow_unicode=True))
    (specs / "claims.yaml").write_text(_claims_yaml())
    return specs


def _fill(composer, seeds=(0, 1, 2)) -> dict[tuple[str, int], str]:
    keys = {}
    for row, numbers in NUMBERS.items():
        for seed in seeds:
            plan = plan_of(composer, "eval", OVERRIDES[row], seed, row)
            make_done(plan, eval_metrics(*numbers[seed]))
            keys[(row, seed)] = plan.key
    return keys


def _settings(tmp_path: Path, **options) -> ReportSettings:
    return ReportSettings(root=ROOT, overrides=(f"paths.root_dir={tmp_path}",),
                          specs_dir=_specs_dir(tmp_path), out_dir=tmp_path / "reports",
                          **options)  # fmt: skip


def _claims_csv(tmp_path: Path) -> dict[tuple[str, str], dict[str, str]]:
    text = (tmp_path / "reports" / "claims.csv").read_text()
    return {(line["claim"], line["part"]): line for line in csv.DictReader(io.StringIO(text))}


def test_the_constructed_claims_get_their_known_verdicts(composer, tmp_path) -> None:
    keys = _fill(composer)
    summary = generate(_settings(tmp_path, seeds=(0, 1, 2)))
    assert summary.ok
    assert {v.claim.id: v.verdict for v in summary.claims} == {
        claim_id: verdict for claim_id, (_, verdict) in CLAIMS.items()}  # fmt: skip
    lines = _claims_csv(tmp_path)
    # must_hold: meva − vme_only per seed, paired by seed; the 95 % t interval with 2 dof.
    line = lines[("must_hold", "1")]
    differences = [-30.0, -32.0, -29.0]
    half = T_975[2] * statistics.stdev(differences) / math.sqrt(3)
    assert [float(q) for q in line["quantities"].split(";")] == differences
    assert float(line["mean"]) == pytest.approx(statistics.fmean(differences))
    assert (float(line["ci_low"]), float(line["ci_high"])) == pytest.approx(
        (statistics.fmean(differences) - half, statistics.fmean(differences) + half)
    )
    assert (line["n"], line["n_requested"], line["seeds"]) == ("3", "3", "0;1;2")
    assert line["verdict"] == "holds"
    meva, vme_only = ([keys[(row, s)] for s in range(3)] for row in ("meva", "vme_only"))
    assert line["keys"] == ";".join(meva + vme_only)
    assert line["paper_values"] == "86.9;118.1"
    assert float(line["paper"]) == pytest.approx(86.9 - 118.1)
    assert line["ours_means"] == "91.0;121.33333333333333" and line["ours_n"] == "3;3"
    assert line["corpus"] == "motion=synthetic, video=synthetic, body=builtin"  # one, for now
    # Relative: 100 · (meva / vme_only − 1) per seed, against −50 % and −80 %.
    pairs = zip(NUMBERS["meva"], NUMBERS["vme_only"], strict=True)
    relative = [100 * (a[2] / b[2] - 1) for a, b in pairs]
    for claim_id, claimed in (("at_least_half_lower", "< -50 %"),
                              ("at_least_80_percent_lower", "< -80 %")):  # fmt: skip
        line = lines[(claim_id, "1")]
        assert [float(q) for q in line["quantities"].split(";")] == pytest.approx(relative)
        assert (line["unit"], line["claimed"]) == ("%", claimed)
    line = lines[("at_least_half_lower", "1")]
    assert -80 < float(line["ci_low"]) < float(line["ci_high"]) < -50  # so: holds, and fails
    assert lines[("equal_or_better", "1")]["claimed"] == "< 5 %"
    missing = lines[("never_run", "1")]
    assert (missing["verdict"], missing["n"], missing["reason"]) == (
        "not run",
        "0",
        "row 'no_ste': not run",
    )
    # One part of three fails, so the claim does; the others are still reported.
    assert [lines[("one_part_fails", p)]["verdict"] for p in "12"] == ["holds", "fails"]
    assert {lines[("one_part_fails", p)]["claim_verdict"] for p in "12"} == {"fails"}
    # supp. Table 3's rows are the same artifacts as Table 4's (same configs, same keys).
    assert lines[("read_from_another_table", "1")]["keys"] == lines[("must_hold", "1")]["keys"]

    md = (tmp_path / "reports" / "claims.md").read_text()
    assert RULE in md
    corpus = "motion=synthetic, video=synthetic, body=builtin"
    assert (f"| `must_hold` | constructed claim must_hold. | Table 4 (constructed) | {corpus} "
            "| 3/3 | **holds** |") in md  # fmt: skip
    assert ("| 1. Table 4 · 3DPW · MPJPE | `meva − vme_only` | < 0 mm | 86.9 vs 118.1: -31.2 | "
            "91.0 ± 1.0 vs 121.3 ± 1.5 | -30.3 [-34.1, -26.5] | 3/3 | holds |") in md  # fmt: skip
    assert "| 1. Supplementary Table 3 · 3DPW · MPJPE | `meva − no_ste` |" in md
    assert "| not run | 0/3 | not run |" in md and "- Part 1 (motion=synthetic" in md
    index = (tmp_path / "reports" / "README.md").read_text()
    assert ("[claims.md](claims.md) · [csv](claims.csv) (holds 4, fails 3, inconclusive 2, "
            "not run 2)") in index  # fmt: skip
    # The index's findings: one sentence per claim, from the same verdicts as the page.
    assert (f"- “constructed claim must_hold” (`must_hold`) on `{corpus}`: **holds**, with "
            "Table 4 · 3DPW · MPJPE `meva − vme_only` = -30.3 mm, 95 % interval [-34.1, -26.5], "
            "n = 3 of 3 (claimed < 0 mm: holds).") in index  # fmt: skip
    assert ("**not run**, with Supplementary Table 3 · 3DPW · MPJPE `meva − no_ste` not run "
            "(row 'no_ste': not run).") in index  # fmt: skip
    findings = index.split("## Findings")[1].split("## Figures")[0]
    assert [line.split("(`")[1].split("`)")[0] for line in findings.splitlines()
            if line.startswith("- ")] == list(CLAIMS)  # fmt: skip


def test_one_seed_is_inconclusive_and_a_missing_seed_is_said(composer, tmp_path) -> None:
    keys = _fill(composer)
    one = generate(_settings(tmp_path, seeds=(0,), tables=(), figures=(),
                             claims=("must_hold", "must_fail")))  # fmt: skip
    assert [v.verdict for v in one.claims] == ["inconclusive", "inconclusive"]
    line = _claims_csv(tmp_path)[("must_hold", "1")]
    assert (line["quantities"], line["ci_low"], line["reason"]) == (
        "-30.0",
        "",
        "one seed: no interval",
    )
    assert (
        "| -30.0 (no interval) | 1/1 | inconclusive |"
        in (tmp_path / "reports" / "claims.md").read_text()
    )
    # A claim asked for by name builds the tables it reads (here only Table 4), not the others.
    assert sorted(p.name for p in one.written) == ["claims.csv", "claims.md", f"{T4}.csv",
                                                   f"{T4}.md"]  # fmt: skip
    # Seed 2 of vme_only gone: 2 of 3 seeds pair up, judged with 1 dof, and the page says so.
    from meva.store import RunStore

    RunStore(tmp_path / "runs").artifact("eval", keys[("vme_only", 2)]).delete()
    two = generate(_settings(tmp_path, seeds=(0, 1, 2), claims=("must_hold",)))
    line = _claims_csv(tmp_path)[("must_hold", "1")]
    assert (line["n"], line["n_requested"], line["seeds"]) == ("2", "3", "0;1")
    assert float(line["ci_low"]) == pytest.approx(-31 - T_975[1] * statistics.stdev([-30, -32])
                                                  / math.sqrt(2))  # fmt: skip
    assert line["reason"] == "2 of 3 requested seeds paired" and two.claims[0].verdict == "holds"


def test_claims_are_judged_only_when_asked_or_when_every_table_is_built(composer, tmp_path):
    _fill(composer, seeds=(0,))
    summary = generate(_settings(tmp_path, tables=(T4,), figures=()))
    assert summary.claims == () and not (tmp_path / "reports" / "claims.md").exists()
    with pytest.raises(ValueError, match=r"claims=nope: unknown \['nope'\]"):
        generate(_settings(tmp_path, claims=("nope",)))
    generate(_settings(tmp_path, tables=(T4,), claims=()))
    assert not (tmp_path / "reports" / "claims.md").exists()


def test_a_wrong_claims_file_gets_an_error_page_and_no_verdicts(tmp_path) -> None:
    settings = _settings(tmp_path, tables=(), figures=(), claims="all")
    (settings.specs_dir / "claims.yaml").write_text(GOOD.replace("row: meva,", "row: mevaa,"))
    summary = generate(settings)
    assert summary.claims == () and not summary.ok
    page = (tmp_path / "reports" / "claims.md").read_text()
    assert "claims.yaml, claim 'c', part 1: 'row': 'mevaa' is not a row of" in page
    assert not (tmp_path / "reports" / "claims.csv").exists()


def test_a_corpus_variant_is_its_own_table_and_its_claims_are_judged_beside(
    composer, tmp_path
) -> None:
    """Table 4 gains a variant on other data (``corpora``): its rows run with the variant's
    overrides first, it is written as ``<table>_<id>``, and each claim that reads only Table 4
    is judged on both; a claim reading supp. Table 3 (no variant) only on the base data."""
    _fill(composer)
    variant = "video.seed=7"  # other data, so other keys: the built-in benchmark filmed again
    flipped = {"meva": "vme_only", "vme_only": "meva", "no_pretrained_vae": "no_pretrained_vae"}
    for row in NUMBERS:
        for seed in range(3):  # on the variant, meva and vme_only swap numbers
            plan = plan_of(composer, "eval", [variant, *OVERRIDES[row]], seed, row)
            make_done(plan, eval_metrics(*NUMBERS[flipped[row]][seed]))

    def settings(**options) -> ReportSettings:
        chosen = _settings(tmp_path, **options)
        path = chosen.specs_dir / f"{T4}.yaml"
        spec = yaml.safe_load(path.read_text())
        spec["corpora"] = [{"id": "refilmed", "label": "filmed again", "overrides": [variant]}]
        path.write_text(yaml.safe_dump(spec, allow_unicode=True))
        return chosen

    summary = generate(settings(seeds=(0, 1, 2)))
    assert summary.ok, (summary.spec_errors, [t.problems for t in summary.tables])
    names = [t.spec.name for t in summary.tables]
    assert f"{T4}_refilmed" in names and f"{S3}_refilmed" not in names
    page = (tmp_path / "reports" / f"{T4}_refilmed.md").read_text()
    assert page.startswith("# Table 4 — ") and "(filmed again)" in page.splitlines()[0]
    verdicts = [(v.claim.id, v.corpus, v.verdict) for v in summary.claims]
    base = "motion=synthetic, video=synthetic, body=builtin"
    assert ("must_hold", base, "holds") in verdicts
    assert ("must_hold", f"refilmed: {base}", "fails") in verdicts  # meva is the worse one there
    assert [v for v in verdicts if v[0] == "read_from_another_table"] == [
        ("read_from_another_table", base, "holds")]  # fmt: skip
    assert len(verdicts) == len(CLAIMS) + sum(
        1 for parts, _ in CLAIMS.values() if all(p not in ("missing", "mrr") for p in parts)
    )
    # Asking for the base table builds its variant too; a variant can be asked for alone.
    only = generate(settings(tables=(T4,), figures=()))
    assert [t.spec.name for t in only.tables] == [T4, f"{T4}_refilmed"]
    alone = generate(settings(tables=(f"{T4}_refilmed",), figures=()))
    assert [t.spec.name for t in alone.tables] == [f"{T4}_refilmed"]
    # A variant whose data is absent (real mocap, no ../shared/data under tmp_path): its claims
    # are "not run" on that corpus, the base verdicts stand, and the report is still ok.
    variant = "motion=mocap"
    absent = generate(settings(seeds=(0, 1, 2), claims=("must_hold",)))
    assert absent.ok and [(v.corpus.split(":")[0], v.verdict) for v in absent.claims] == [
        ("motion=synthetic, video=synthetic, body=builtin", "holds"),
        ("refilmed", "not run"),
    ]


def test_a_corpus_variant_named_like_another_spec_file_is_refused(tmp_path) -> None:
    specs = tmp_path / "ablations"
    specs.mkdir()
    spec = yaml.safe_load((ABLATIONS / f"{T4}.yaml").read_text())
    spec.pop("corpora", None)
    (specs / "t_x.yaml").write_text(yaml.safe_dump(spec, allow_unicode=True))
    spec["corpora"] = [{"id": "x", "label": "other data", "overrides": ["video.seed=7"]}]
    (specs / "t.yaml").write_text(yaml.safe_dump(spec, allow_unicode=True))
    summary = generate(ReportSettings(root=ROOT, overrides=(f"paths.root_dir={tmp_path}",),
                                      specs_dir=specs, out_dir=tmp_path / "reports",
                                      figures=(), claims=()))  # fmt: skip
    assert summary.spec_errors == (
        "t.yaml: corpus variant 'x' is named 't_x', as another spec file is",)  # fmt: skip
    assert [t.spec.name for t in summary.tables] == ["t_x"] and not summary.ok
