"""Tables from the run store: mean ± std over seeds with n, the paper beside ours, every number
traceable to a listed key, and missing, failed, broken or invalid rows marked, never a crash."""

from __future__ import annotations

import csv
import io
import shutil
import statistics
from pathlib import Path

import pytest
from report_fixtures import ABLATIONS, CARD, ROOT, eval_metrics, make_done, plan_of, vae_metrics

from meva.report import ReportSettings, generate
from meva.report.failures import record_failure
from meva.store import RunStore

TABLE4 = "table4_meva_ablation"
# Chosen numbers per (row, seed): (MPJPE, PA-MPJPE, ACC-ERR) on the wild test set.
NUMBERS = {("vme_only", 0): (120.0, 70.0, 15.0), ("vme_only", 1): (124.0, 72.0, 16.0),
           ("no_pretrained_vae", 0): (100.0, 60.0, 14.0),
           ("no_pretrained_vae", 1): (98.0, 61.0, 13.0),
           ("meva", 0): (90.0, 55.0, 11.0), ("meva", 1): (92.0, 53.0, 12.0),
           ("meva_vae_encoder_code", 0): (89.0, 54.0, 10.0),
           ("meva_vae_encoder_code", 1): (88.0, 52.0, 10.5)}  # fmt: skip
OVERRIDES = {"vme_only": ["+ablation=vme_only"],
             "no_pretrained_vae": ["+ablation=no_pretrained_vae"], "meva": [],
             "meva_vae_encoder_code": ["+ablation=vae_encoder_code"]}  # fmt: skip


def _settings(tmp_path: Path, **options) -> ReportSettings:
    options.setdefault("tables", (TABLE4,))
    options.setdefault("figures", ())
    return ReportSettings(root=ROOT, overrides=(f"paths.root_dir={tmp_path}",),
                          out_dir=tmp_path / "reports", **options)  # fmt: skip


def _per_sequence(artifact) -> None:
    """The eval stage's per_sequence.json: each test set's card with its frame count."""
    cards = {name: {"card": f"{CARD} | {n} frames, 2 sequences", "per_sequence": {}}
             for name, n in (("wild", 600), ("studio", 500))}  # fmt: skip
    artifact.write_json("per_sequence.json", cards)


def _fill(composer, seeds=(0, 1)) -> dict[tuple[str, int], str]:
    """Done eval artifacts for Table 4's rows; returns (row, seed) → eval key."""
    keys = {}
    for (row, seed), numbers in NUMBERS.items():
        if seed in seeds:
            plan = plan_of(composer, "eval", OVERRIDES[row], seed, row)
            make_done(plan, eval_metrics(*numbers), _per_sequence)
            keys[(row, seed)] = plan.key
    return keys


def _csv(tmp_path: Path, name: str = TABLE4) -> list[dict[str, str]]:
    text = (tmp_path / "reports" / f"{name}.csv").read_text()
    return list(csv.DictReader(io.StringIO(text)))


def _md(tmp_path: Path, name: str = TABLE4) -> str:
    return (tmp_path / "reports" / f"{name}.md").read_text()


def test_mean_std_and_n_over_seeds_next_to_the_paper(composer, tmp_path) -> None:
    keys = _fill(composer)
    summary = generate(_settings(tmp_path, seeds=(0, 1)))
    assert summary.ok
    line = next(r for r in _csv(tmp_path) if r["row_id"] == "meva" and r["metric"] == "mpjpe")
    assert float(line["ours_mean"]) == pytest.approx(91.0)
    assert float(line["ours_std"]) == pytest.approx(statistics.stdev([90.0, 92.0]))
    assert (line["n"], line["n_requested"], line["paper"], line["status"]) == ("2", "2", "86.9",
                                                                              "done")  # fmt: skip
    assert line["ours_source"] == "wild" and line["paper_dataset"] == "3DPW"
    assert line["keys"] == f"{keys[('meva', 0)]};{keys[('meva', 1)]}" and line["seeds"] == "0;1"
    md = _md(tmp_path)
    assert "| MEVA | 91.0 ± 1.4 / 54.0 ± 1.4 / 11.5 ± 0.7 | 86.9 / 54.7 / 11.6 | 2/2 | done |" in md
    assert "| 3DPW: ours (wild) | 3DPW: paper |" in md
    # The protocol card of the test set the table shows, with its frames (one for every row).
    assert (
        "\n- `wild: joints=common14 | pelvis=mid(2,3) | test card | 600 frames, 2 sequences`\n"
        in md
    )
    assert "studio: joints" not in md
    assert "experiment=quickstart" in md and "Not run yet" not in md


def test_table4_notes_the_within_window_motion_of_every_row(composer, tmp_path) -> None:
    """note_metrics are printed per row under the table (mean ± std over seeds), not as
    columns; an artifact without them shows them missing without making the table fail."""
    for (row, seed), numbers in NUMBERS.items():
        metrics = eval_metrics(*numbers)
        if row != "no_pretrained_vae":  # an artifact from before the measure
            motion = {"vme_motion_error": 40.0 + seed, "motion_error": 30.0 - seed,
                      "gt_motion": 38.0}  # fmt: skip
            metrics["test"]["wild"].update(motion)
            metrics["recipe"] = "paper losses (no latent matching)"
        make_done(plan_of(composer, "eval", OVERRIDES[row], seed, row), metrics, _per_sequence)
    summary = generate(_settings(tmp_path, seeds=(0, 1)))
    assert summary.ok
    md = _md(tmp_path)
    notes = md.split("## Notes")[1].split("## Protocol")[0]
    assert ("- MEVA, 3DPW (wild): VME motion err 40.5 ± 0.7 / MRR motion err 29.5 ± 0.7 / "
            "GT motion 38.0 ± 0.0") in notes  # fmt: skip
    assert "- MEVA-without using pretrained VAE, 3DPW (wild): missing\n" in notes
    assert "VME motion err" not in md.split("## Notes")[0].split("\n\n")[2]  # not a column
    assert all(r["metric"] in ("mpjpe", "pa_mpjpe", "accel_error") for r in _csv(tmp_path))
    # The card says which training recipe ran.
    assert "600 frames, 2 sequences | recipe: paper losses (no latent matching)` (rows:" in md


def test_every_number_traces_to_a_key_listed_in_the_table(composer, tmp_path) -> None:
    _fill(composer)
    generate(_settings(tmp_path, seeds=(0, 1)))
    md, store = _md(tmp_path), RunStore(tmp_path / "runs")
    lines = [r for r in _csv(tmp_path) if r["ours_mean"]]
    assert len(lines) == 12  # 4 rows × 3 metrics
    for line in lines:
        keys = line["keys"].split(";")
        assert len(keys) == int(line["n"]) == 2
        values = []
        for key in keys:
            assert f"eval `{key}`" in md  # listed in the Markdown's runs
            metrics = store.artifact("eval", key).read_json("metrics.json")
            values.append(metrics["test"][line["ours_source"]][line["metric"]])
        assert float(line["ours_mean"]) == pytest.approx(statistics.fmean(values))


def test_deleting_one_artifact_makes_exactly_that_cell_not_run(composer, tmp_path) -> None:
    keys = _fill(composer, seeds=(0,))
    generate(_settings(tmp_path))
    before, md_before = _csv(tmp_path), _md(tmp_path)
    RunStore(tmp_path / "runs").artifact("eval", keys[("vme_only", 0)]).delete()
    generate(_settings(tmp_path))
    after = _csv(tmp_path)
    changed = [(b["row_id"], b["metric"]) for b, a in zip(before, after, strict=True) if a != b]
    assert changed == [("vme_only", "mpjpe"), ("vme_only", "pa_mpjpe"), ("vme_only", "accel_error")]
    for line in after[:3]:
        assert (line["ours_mean"], line["n"], line["status"], line["keys"]) == ("", "0", "not run",
                                                                                "")  # fmt: skip
    md = _md(tmp_path)
    assert "| MEVA-VME only | not run | 118.1 / 73.7 / 15.4 | 0/1 | not run |" in md
    assert "python src/run.py -m experiment=quickstart stage=all" in md  # the command to run it
    unchanged = [line for line in md_before.splitlines() if "MEVA-VME" not in line
                 and "vme_only" not in line and "Not run" not in line]  # fmt: skip
    assert all(line in md.splitlines() for line in unchanged)


def test_a_failed_run_is_marked_with_its_reason(composer, tmp_path) -> None:
    _fill(composer, seeds=(0,))
    plan = plan_of(composer, "eval", ["+ablation=vme_only"], 0, "vme_only")
    RunStore(plan.runs_dir).artifact("eval", plan.key).delete()
    error = ValueError("vae.model.window=500 is longer than every clip")
    record_failure(plan.runs_dir, plan.stages, error, plan.command)
    summary = generate(_settings(tmp_path))
    md = _md(tmp_path)
    assert "| MEVA-VME only | failed | 118.1 / 73.7 / 15.4 | 0/1 | failed |" in md
    assert "ValueError: vae.model.window=500 is longer than every clip" in md
    assert summary.ok  # an earlier run's failure is reported, not an error of this invocation
    # A later success makes the record moot.
    make_done(plan, eval_metrics(1.0, 2.0, 3.0))
    generate(_settings(tmp_path))
    assert "| MEVA-VME only | 1.0 / 2.0 / 3.0 |" in _md(tmp_path)


def test_a_broken_artifact_and_a_missing_metric_are_marked(composer, tmp_path) -> None:
    keys = _fill(composer, seeds=(0,))
    metrics_file = tmp_path / "runs" / "eval" / keys[("meva", 0)] / "metrics.json"
    metrics_file.write_text(metrics_file.read_text().replace("90.0", "80.0"))
    plan = plan_of(composer, "eval", ["+ablation=no_pretrained_vae"], 0, "no_pretrained_vae")
    RunStore(plan.runs_dir).artifact("eval", plan.key).delete()
    partial = eval_metrics(1.0, 2.0, 3.0)
    del partial["test"]["wild"]["accel_error"]
    make_done(plan, partial)
    summary = generate(_settings(tmp_path))
    md = _md(tmp_path)
    assert "| MEVA | broken | 86.9 / 54.7 / 11.6 | 0/1 | broken |" in md
    assert "metrics.json: content changed" in md and "force=true" in md
    assert "| MEVA-without using pretrained VAE | 1.0 / 2.0 / missing |" in md
    assert f"({plan.stage} {plan.key}): metrics.json has no test.wild.accel_error" in md
    assert not summary.ok  # a table with a problem


def _spec_copy(tmp_path: Path, replace: tuple[str, str] | None = None) -> Path:
    specs = tmp_path / "ablations"
    specs.mkdir(exist_ok=True)
    text = (ABLATIONS / f"{TABLE4}.yaml").read_text()
    if replace:
        assert replace[0] in text
        text = text.replace(*replace)
    (specs / f"{TABLE4}.yaml").write_text(text)
    return specs


def test_a_spec_with_an_unknown_override_gives_a_table_that_says_so(composer, tmp_path) -> None:
    _fill(composer, seeds=(0,))
    specs = _spec_copy(tmp_path, ('["+ablation=vme_only"]', '["+ablation=vme_onyl"]'))
    summary = generate(_settings(tmp_path, specs_dir=specs))
    md = _md(tmp_path)
    assert "| MEVA-VME only | invalid | 118.1 / 73.7 / 15.4 | 0/1 | invalid |" in md
    message = "table4_meva_ablation.yaml, row 'vme_only': override '+ablation=vme_onyl' does not "
    assert message in md and "Could not find 'ablation/vme_onyl'" in md
    assert "| MEVA | 90.0 / 55.0 / 11.0 |" in md  # the other rows are still there
    assert not summary.ok and any(message in p for p in summary.tables[0].problems)


def test_a_spec_missing_a_paper_column_gives_a_table_that_says_so(composer, tmp_path) -> None:
    _fill(composer, seeds=(0,))
    specs = _spec_copy(tmp_path, ("{mpjpe: 95.9, pa_mpjpe: 59.7, accel_error: 14.1}",
                                  "{mpjpe: 95.9, pa_mpjpe: 59.7}"))  # fmt: skip
    summary = generate(_settings(tmp_path, specs_dir=specs))
    md = _md(tmp_path)
    assert "| 100.0 / 60.0 / 14.0 | 95.9 / 59.7 / missing in spec |" in md
    assert ("table4_meva_ablation.yaml, row 'no_pretrained_vae': paper value missing for column "
            "'3DPW' / ACC-ERR") in md  # fmt: skip
    assert not summary.ok


def test_an_unreadable_spec_gets_a_page_and_an_index_entry(tmp_path) -> None:
    specs = _spec_copy(tmp_path)
    (specs / "table9_broken.yaml").write_text("title: x\nstage: eval\nrows: 3\n")
    shutil.copy(ABLATIONS / "figures.yaml", specs / "figures.yaml")
    summary = generate(ReportSettings(root=ROOT, overrides=(f"paths.root_dir={tmp_path}",),
                                      specs_dir=specs, out_dir=tmp_path / "reports"))  # fmt: skip
    page = (tmp_path / "reports" / "table9_broken.md").read_text()
    assert "table9_broken.yaml: 'metrics' must be a non-empty list" in page
    index = (tmp_path / "reports" / "README.md").read_text()
    assert "benchmark_calibration.md" not in index  # no card written here: no link
    assert "## Spec problems" in index and "table9_broken.yaml" in index
    assert "| Table 4 — ablation of MEVA | [table4_meva_ablation.md]" in index
    assert "Not available: row 'meva_paper_windows' not run" in index  # figures listed too
    assert not summary.ok


def test_reported_only_rows_and_columns_without_a_counterpart(composer, tmp_path) -> None:
    meva = plan_of(composer, "eval", [], 0, "meva")
    make_done(meva, eval_metrics(90.0, 55.0, 11.0))
    generate(_settings(tmp_path, tables=("table2_sota",)))
    md = _md(tmp_path, "table2_sota")
    assert ("| HMR (w/ H3.6M SMPL) | reported only | 130.0 / 76.7 / 37.4 | reported only | "
            "124.2 / 89.8 / – | reported only | 88.0 / 56.8 / – |  | reported |") in md  # fmt: skip
    assert (
        "| MEVA (w/o H3.6M SMPL) | 90.0 / 55.0 / 11.0 | 86.9 / 54.7 / 11.6 | no counterpart "
        "| 96.4 / 65.4 / 11.1 | 91.0 / 56.0 / 12.0 | 76.0 / 53.2 / 15.3 | 1/1 | done |"
    ) in md
    assert "| H3.6M: ours (studio) |" in md and "MPI-INF-3DHP: ours (no counterpart)" in md
    assert "MPI-INF-3DHP: the built-in benchmark has no MPI-INF-3DHP stand-in" in md


def test_vae_tables_read_the_reference_methods(composer, tmp_path) -> None:
    plan = plan_of(composer, "vae", [], 0, "motion_vae")
    make_done(plan, vae_metrics(60.0))
    generate(_settings(tmp_path, tables=("table1_vae_reconstruction",)))
    lines = {(r["row_id"], r["dataset"], r["metric"]): r
             for r in _csv(tmp_path, "table1_vae_reconstruction")}  # fmt: skip
    assert lines[("motion_vae", "val", "mpjpe")]["ours_mean"] == "60.0"
    assert lines[("static_oracle", "test", "mpjpe")]["ours_mean"] == "71.0"
    assert lines[("pca", "test", "accel_error")]["ours_mean"] == "24.0"
    assert lines[("pca", "test", "accel_error")]["paper"] == "not in paper"
    assert lines[("motion_vae", "train", "mpjpe")]["status"] == "no counterpart"
    assert lines[("motion_vae", "train", "mpjpe")]["paper"] == "72.7"
    card = "- `joint_set=common14 | window=30 | frames test 301, val 300`"
    assert card in _md(tmp_path, "table1_vae_reconstruction")


def test_regenerating_from_the_same_store_gives_the_same_files(composer, tmp_path) -> None:
    _fill(composer, seeds=(0,))
    specs = _spec_copy(tmp_path)
    shutil.copy(ABLATIONS / "table2_sota.yaml", specs)
    settings = _settings(tmp_path, tables=None, figures=None, specs_dir=specs)
    first = generate(settings)
    texts = {p: p.read_text() for p in first.written}
    assert sorted(p.name for p in first.written) == [
        "README.md", "table2_sota.csv", "table2_sota.md", "table2_sota_mocap.csv",
        "table2_sota_mocap.md", f"{TABLE4}.csv", f"{TABLE4}.md", f"{TABLE4}_mocap.csv",
        f"{TABLE4}_mocap.md"]  # fmt: skip
    assert first.ok  # the real-motion variants: no data under tmp_path, which is no problem
    generate(settings)
    assert all(p.read_text() == text for p, text in texts.items())
    index = texts[tmp_path / "reports" / "README.md"]
    assert "| Table 4 — ablation of MEVA | [table4_meva_ablation.md](table4_meva_ablation.md) · " \
           "[csv](table4_meva_ablation.csv) | 4/4 rows done |" in index  # fmt: skip
    # Table 2: MEVA done; VIBE and the two keypoint rows (VIBE, MEVA) not run; the three
    # released checkpoints' rows no data (simulated features are not what they read), one run each.
    assert "| 1/7 rows done (no data, not run) |" in index
    table2 = texts[tmp_path / "reports" / "table2_sota.md"]
    assert ("| MEVA, released checkpoint (meva_3dpw.pth.tar) | no data | not in paper | no data | "
            "not in paper | no data | not in paper | 0/1 | no data |") in table2  # fmt: skip
    assert (
        "row 'vibe_released_w_3dpw': video=synthetic: a released model reads the ResNet-50 "
        "features of real video; build the report with video=vibe_db body=smpl"
    ) in table2
    assert "released.checkpoint=/" not in table2  # no resolved path of this machine
    # The real-motion variant of Table 4, without ../shared/data under tmp_path: every row says
    # "no data" with the missing folder, and the report is still ok (no spec problem).
    assert (f"[{TABLE4}_mocap.md]({TABLE4}_mocap.md) · [csv]({TABLE4}_mocap.csv) | 0/4 rows "
            "done (no data) |") in index  # fmt: skip
    page = texts[tmp_path / "reports" / f"{TABLE4}_mocap.md"]
    assert page.startswith("# Table 4 — ablation of MEVA (real mocap: videos of Bandai-Namco")
    assert "| MEVA | no data | 86.9 / 54.7 / 11.6 | 0/1 | no data |" in page
    assert "- Data: not on this machine (FileNotFoundError: motion.root=" in page
    assert "| meva | 0 | no data | | | `motion=mocap` | table4_meva_ablation.yaml, row 'meva': " \
           "its data is absent: FileNotFoundError: motion.root=" in page  # fmt: skip
    assert "## Problems" not in page
    # A calibration card beside the tables is linked from the index.
    (tmp_path / "reports" / "benchmark_calibration.md").write_text("# Benchmark calibration card")
    generate(settings)
    index = (tmp_path / "reports" / "README.md").read_text()
    assert "[benchmark_calibration.md](benchmark_calibration.md)" in index
    assert index.index("benchmark_calibration.md") < index.index("| table | files | status |")


def test_rows_selected_on_test_data_are_flagged(tmp_path) -> None:
    """A run that chose its checkpoint on a test database (video.select_on_test=true) has its
    row labelled "selected on test" in the Markdown and the CSV."""
    from meva.report.compose import RowComposer

    extra = [f"paths.root_dir={tmp_path}", "+video.select_on_test=true"]
    composer = RowComposer(ROOT, "quickstart", extra)
    for (row, seed), numbers in NUMBERS.items():
        if seed == 0:
            make_done(plan_of(composer, "eval", OVERRIDES[row], seed, row),
                      eval_metrics(*numbers), _per_sequence)  # fmt: skip
    settings = ReportSettings(root=ROOT, overrides=tuple(extra), out_dir=tmp_path / "reports",
                              tables=(TABLE4,), figures=(), seeds=(0,))  # fmt: skip
    assert generate(settings).ok
    md = _md(tmp_path)
    assert "| MEVA (selected on test) | 90.0 / 55.0 / 11.0 |" in md
    assert {r["label"] for r in _csv(tmp_path) if r["row_id"] == "meva"} == {
        "MEVA (selected on test)"
    }


def test_rows_validated_off_test_carry_no_flag(composer, tmp_path) -> None:
    _fill(composer, seeds=(0,))
    generate(_settings(tmp_path, seeds=(0,)))
    assert "selected on test" not in _md(tmp_path)
