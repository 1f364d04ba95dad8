"""The shipped specs: they load cleanly and hold the paper's numbers exactly (checked against
MEVA_REFERENCE.md Appendix B when it is there); bad specs give messages naming file, row, column."""

from __future__ import annotations

import re
from pathlib import Path

import pytest
from report_fixtures import ABLATIONS, ROOT

from meva.report.specs import (
    SpecError,
    corpus_variants,
    load_figure_specs,
    load_table_spec,
    table_spec_paths,
)

REFERENCE = ROOT / ".." / "shared" / "MEVA_REFERENCE.md"
TABLES = ("table1_vae_reconstruction", "table2_sota", "table3_vae_augmentation",
          "table4_meva_ablation", "supp_table1_average_filter", "supp_table2_window",
          "supp_table3_components")  # fmt: skip
# Appendix B heading → spec.
HEADINGS = {"Table 1": "table1_vae_reconstruction", "Table 2": "table2_sota",
            "Table 3": "table3_vae_augmentation", "Table 4": "table4_meva_ablation",
            "Supplementary Table 1": "supp_table1_average_filter",
            "Supplementary Table 2": "supp_table2_window",
            "Supplementary Table 3": "supp_table3_components"}  # fmt: skip

GOOD = """
title: T
stage: eval
seeds: [0]
metrics:
  - {id: mpjpe, label: MPJPE, unit: mm}
  - {id: accel_error, label: ACC-ERR, unit: mm/frame²}
datasets:
  - {id: a, paper: 3DPW, ours: wild}
rows:
  - id: meva
    label: MEVA
    overrides: []
    paper:
      3DPW: {mpjpe: 86.9, accel_error: 11.6}
"""


def _write(tmp_path: Path, text: str, name: str = "t.yaml") -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


def test_every_shipped_spec_loads_without_problems() -> None:
    paths = table_spec_paths(ABLATIONS)
    assert [p.stem for p in paths] == list(TABLES)  # the paper's order
    for path in paths:
        spec = load_table_spec(path)
        assert spec.problems == (), [str(p) for p in spec.problems]
        assert spec.seeds == (0, 1, 2)
        assert [m.id for m in spec.metrics] == ["mpjpe", "pa_mpjpe", "accel_error"]
        for row in spec.rows:
            assert row.reported_only or row.overrides is not None
    figures = load_figure_specs(ABLATIONS / "figures.yaml")
    kinds = [(f.id, f.kind) for f in figures]
    assert kinds == [("supp_fig1_accel_seams", "accel_over_time"),
                     ("fig4_coarse_fine", "coarse_vs_fine"),
                     ("fig4_coarse_fine_vae_encoder", "coarse_vs_fine"),
                     ("fig4_coarse_fine_code_projection", "coarse_vs_fine")]  # fmt: skip


def _appendix_b() -> dict[str, dict[str, dict[str, list[float | None]]]]:
    """Appendix B as {spec: {row label: {column: [MPJPE, PA-MPJPE, ACC-ERR]}}}."""
    text = REFERENCE.read_text(encoding="utf-8").split("## Appendix B")[1]
    tables: dict[str, dict[str, dict[str, list[float | None]]]] = {}
    for block in text.split("\n**")[1:]:
        heading = re.match(r"(Supplementary Table \d|Table \d)", block)
        if not heading:
            continue
        lines = [line for line in block.splitlines() if line.startswith("|")]
        columns = [c.strip() for c in lines[0].strip("|").split("|")][1:]
        rows = {}
        for line in lines[2:]:
            label, *cells = [c.strip() for c in line.strip("|").split("|")]
            rows[label] = {
                col: [None if v.strip() == "–" else float(v) for v in cell.split("/")]
                for col, cell in zip(columns, cells, strict=True)
            }
        tables[HEADINGS[heading.group(1)]] = rows
    return tables


def test_paper_numbers_are_appendix_b_exactly() -> None:
    if not REFERENCE.is_file():
        pytest.skip(f"{REFERENCE} is not here to check the numbers against")
    reference = _appendix_b()
    assert set(reference) == set(TABLES)
    for name in TABLES:
        spec = load_table_spec(ABLATIONS / f"{name}.yaml")
        paper_rows = [r for r in spec.rows if r.in_paper]
        assert [r.label for r in paper_rows] == list(reference[name]), name
        for row in paper_rows:
            for column, values in reference[name][row.label].items():
                dataset = column if spec.stage == "eval" else f"3DPW {column}"
                got = [row.paper_value(dataset, m.id) for m in spec.metrics]
                assert got == values, (name, row.id, column)


def test_missing_and_unknown_paper_values_are_problems_naming_file_row_and_column(
    tmp_path: Path,
) -> None:
    text = GOOD.replace("3DPW: {mpjpe: 86.9, accel_error: 11.6}", "3DPW: {mpjpe: 86.9, pve: 1}")
    spec = load_table_spec(_write(tmp_path, text + "  - {id: vibe, label: VIBE, overrides: []}\n"))
    problems = [str(p) for p in spec.problems]
    assert "t.yaml, row 'meva': paper value missing for column '3DPW' / ACC-ERR (null = not " \
           "reported)" in problems  # fmt: skip
    assert any("row 'meva': unknown metric 'pve'" in p for p in problems)
    assert any(p.startswith("t.yaml, row 'vibe': 'paper' is missing") for p in problems)
    assert spec.rows[0].paper_value("3DPW", "accel_error") is None
    wrong_column = load_table_spec(_write(tmp_path, GOOD.replace("      3DPW:", "      3dpw:")))
    messages = " ".join(str(p) for p in wrong_column.problems)
    assert "unknown paper column '3dpw'" in messages
    assert "paper values missing for column '3DPW'" in messages


def test_null_paper_value_means_not_reported_and_is_no_problem(tmp_path: Path) -> None:
    spec = load_table_spec(_write(tmp_path, GOOD.replace("accel_error: 11.6", "accel_error: null")))
    assert spec.problems == ()
    assert spec.rows[0].paper == {"3DPW": {"mpjpe": 86.9, "accel_error": None}}


@pytest.mark.parametrize(
    ("old", "new", "message"),
    [
        ("stage: eval", "stage: video", "t.yaml: 'stage' must be one of ['vae', 'eval']"),
        ("seeds: [0]", "seeds: [0, 0]", "t.yaml: 'seeds' has duplicates"),
        ("overrides: []", "overrides: ['+ablation=no_ste extra']", "row 'meva': override "
         "'+ablation=no_ste extra' is not of the form key=value"),
        ("overrides: []", "overrides: [seed=3]",
         "seed, stage and experiment are set by the report"),
        ("overrides: []", "overrides: +ablation=no_ste", "row 'meva': 'overrides' must be a list"),
        ("    overrides: []", "    reported_only: true\n    overrides: [+ablation=no_ste]",
         "a reported_only row (a cited method) has no overrides"),
        ("    overrides: []", "    released: true\n    overrides: [model=meva]",
         "a released row is run (not reported_only) in an eval table, with a "
         "released.checkpoint=PATH override"),
        ("rows:", "rows: []\nx:", "t.yaml: 'rows' must be a non-empty list"),
        ("  - {id: a, paper: 3DPW, ours: wild}", "  - {id: a, paper: 3DPW}",
         "dataset 'a': 'ours' is required"),
    ],
)  # fmt: skip
def test_fatal_mistakes_raise_naming_the_file(tmp_path: Path, old, new, message) -> None:
    assert old in GOOD
    with pytest.raises(SpecError, match=re.escape(message)):
        load_table_spec(_write(tmp_path, GOOD.replace(old, new)))


def test_duplicate_rows_and_unreadable_yaml(tmp_path: Path) -> None:
    twice = GOOD + GOOD[GOOD.index("  - id: meva") :]
    with pytest.raises(SpecError, match=r"t\.yaml: duplicate row id\(s\) \['meva'\]"):
        load_table_spec(_write(tmp_path, twice))
    with pytest.raises(SpecError, match=r"bad\.yaml: not valid YAML"):
        load_table_spec(_write(tmp_path, "rows: [", "bad.yaml"))
    with pytest.raises(SpecError, match=r"list\.yaml: expected a mapping at the top, got list"):
        load_table_spec(_write(tmp_path, "- 1\n", "list.yaml"))
    with pytest.raises(FileNotFoundError, match="no such spec file"):
        load_table_spec(tmp_path / "absent.yaml")


def test_unknown_keys_are_reported_not_ignored_silently(tmp_path: Path) -> None:
    text = GOOD.replace("    label: MEVA", "    label: MEVA\n    overide: [x=1]")
    spec = load_table_spec(_write(tmp_path, "colour: red\n" + text))
    messages = [str(p) for p in spec.problems]
    assert any(m.startswith("t.yaml: unknown key(s) ['colour']") for m in messages)
    assert any(m.startswith("t.yaml, row 'meva': unknown key(s) ['overide']") for m in messages)


def test_corpus_variants_are_tables_of_their_own_with_the_variants_overrides_first(
    tmp_path: Path,
) -> None:
    text = GOOD.replace("seeds: [0]\n", "seeds: [0]\ncorpora:\n  - {id: real, label: real "
                        "mocap, overrides: [motion=mocap]}\n").replace(
                        "    overrides: []", "    overrides: [+ablation=no_ste]")  # fmt: skip
    spec = load_table_spec(_write(tmp_path, text))
    assert spec.problems == () and spec.base is None
    (real,) = corpus_variants(spec)
    assert (real.name, real.title, real.base, real.variant) == ("t_real", "T (real mocap)", "t",
                                                                "real")  # fmt: skip
    assert real.rows[0].overrides == ("motion=mocap", "+ablation=no_ste")
    assert real.rows[0].paper == spec.rows[0].paper and real.corpora == ()
    assert corpus_variants(load_table_spec(_write(tmp_path, GOOD))) == []
    # The shipped real-motion variants: Tables 1 to 4, on motion=mocap (= experiment=mocap).
    shipped = {p.stem: load_table_spec(p) for p in table_spec_paths(ABLATIONS)}
    assert {n: [v.overrides for v in s.corpora] for n, s in shipped.items() if s.corpora} == {
        "table1_vae_reconstruction": [("motion=mocap",)],
        "table2_sota": [("motion=mocap",)],
        "table3_vae_augmentation": [("motion=mocap",)],
        "table4_meva_ablation": [("motion=mocap",)],
    }


@pytest.mark.parametrize(
    ("variant", "message"),
    [
        ("{id: real, overrides: []}", "corpus variant 'real': 'label' must be a non-empty"),
        ("{id: Real, label: r, overrides: []}", "'id' must be a lower-case identifier"),
        ("{id: real, label: r, overrides: [experiment=paper]}", "seed, stage and experiment"),
    ],
)
def test_a_bad_corpus_variant_is_refused_naming_the_file(tmp_path: Path, variant, message):
    text = GOOD.replace("seeds: [0]\n", f"seeds: [0]\ncorpora:\n  - {variant}\n")
    with pytest.raises(SpecError, match=re.escape(message)):
        load_table_spec(_write(tmp_path, text))
    twice = GOOD.replace("seeds: [0]\n", "seeds: [0]\ncorpora:\n  - {id: r, label: a, "
                         "overrides: []}\n  - {id: r, label: b, overrides: []}\n")  # fmt: skip
    with pytest.raises(SpecError, match=r"t\.yaml: duplicate corpus variant id\(s\) \['r'\]"):
        load_table_spec(_write(tmp_path, twice))
