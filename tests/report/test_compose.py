"""Rows compose to exactly the configs (and keys) ``src/run.py`` would use; overrides that do not
compose become issues naming the spec, the row and the override."""

from __future__ import annotations

from pathlib import Path

from hydra import compose, initialize_config_dir
from report_fixtures import ABLATIONS, ROOT, plan_of

from meva.pipeline import plan_stages
from meva.report.compose import RowComposer, RowIssue, RunPlan
from meva.report.specs import load_table_spec


def _direct_keys(tmp_path: Path, *overrides: str) -> dict[str, str]:
    """The keys src/run.py computes for these overrides (composed by Hydra directly)."""
    with initialize_config_dir(str(ROOT / "conf"), version_base="1.3"):
        cfg = compose("config", overrides=[f"paths.root_dir={tmp_path}", *overrides])
    return {p.stage: p.key for p in plan_stages(cfg)}


def _row_plan(composer: RowComposer, table: str, row_id: str, seed: int = 0) -> RunPlan:
    spec = load_table_spec(ABLATIONS / f"{table}.yaml")
    row = next(r for r in spec.rows if r.id == row_id)
    return plan_of(composer, spec.stage, list(row.overrides), seed, row_id)


def test_keys_are_those_of_the_run_py_command(composer, tmp_path) -> None:
    plan = plan_of(composer, "eval", ["+ablation=vme_only"], seed=1)
    assert plan.overrides == ("experiment=quickstart", "stage=all", f"paths.root_dir={tmp_path}",
                              "+ablation=vme_only")  # fmt: skip
    assert plan.command.endswith("+ablation=vme_only seed=1")
    assert plan.keys == _direct_keys(tmp_path, *plan.overrides, "seed=1")
    assert list(plan.keys) == ["vae", "video", "eval"]
    assert plan.runs_dir == tmp_path / "runs"
    other_seed = plan_of(composer, "eval", ["+ablation=vme_only"], seed=2)
    assert set(other_seed.keys.values()).isdisjoint(plan.keys.values())
    vae = plan_of(composer, "vae", ["+ablation=no_aug"])
    assert list(vae.keys) == ["vae"] and vae.overrides[1] == "stage=vae"


def test_rows_share_the_artifacts_they_should(composer) -> None:
    vibe = _row_plan(composer, "supp_table1_average_filter", "vibe")
    vibe_filter = _row_plan(composer, "supp_table1_average_filter", "vibe_filter")
    meva = _row_plan(composer, "supp_table1_average_filter", "meva")
    meva_filter = _row_plan(composer, "supp_table1_average_filter", "meva_filter")
    # The average filter is an eval-time option: the filtered rows reuse the trained models.
    assert vibe_filter.keys["video"] == vibe.keys["video"] and "vae" not in vibe.keys
    assert vibe_filter.key != vibe.key
    assert meva_filter.keys["video"] == meva.keys["video"] and meva_filter.key != meva.key
    assert vibe_filter.cfg.eval.post_filter == "average" and vibe_filter.cfg.model.name == "vibe"
    # Table 1's VAE is the one MEVA builds on; Table 3's full-augmentation row is the same one.
    table1 = _row_plan(composer, "table1_vae_reconstruction", "motion_vae")
    table3 = _row_plan(composer, "table3_vae_augmentation", "fr_lr_rr")
    assert table1.key == table3.key == meva.keys["vae"]
    # One MEVA row across tables: one set of artifacts.
    assert _row_plan(composer, "table2_sota", "meva").keys == meva.keys
    assert _row_plan(composer, "table4_meva_ablation", "no_pretrained_vae").keys.keys() == {
        "video", "eval"}  # fmt: skip


def test_config_values_and_data_summary(composer) -> None:
    vibe_90 = _row_plan(composer, "supp_table2_window", "vibe_90")
    assert vibe_90.config_value("model.seqlen") == 90
    assert vibe_90.config_value("model.no_such_key") == "?"
    assert vibe_90.data_name == "synthetic"
    assert vibe_90.data_summary() == "motion=synthetic, video=synthetic, body=builtin"


def test_an_override_that_does_not_compose_is_named_with_spec_and_row(composer) -> None:
    issue = composer.plan("eval", "bad", ["+ablation=no_ste", "+ablation=nope"], 0,
                          "t4.yaml, row 'bad'")  # fmt: skip
    assert isinstance(issue, RowIssue)
    assert issue.message.startswith("t4.yaml, row 'bad': override '+ablation=nope' does not "
                                    "compose: ")  # fmt: skip
    typo = composer.plan("eval", "typo", ["model.use_stee=false"], 0, "t4.yaml, row 'typo'")
    assert isinstance(typo, RowIssue)
    assert "override 'model.use_stee=false' does not compose" in typo.message
    assert "Config search path" not in typo.message  # Hydra's long dump is cut


def test_a_bad_report_override_is_not_blamed_on_the_spec(tmp_path: Path) -> None:
    composer = RowComposer(ROOT, "bogus", [f"paths.root_dir={tmp_path}"])
    issue = composer.plan("eval", "meva", [], 0, "t4.yaml, row 'meva'")
    assert isinstance(issue, RowIssue)
    assert "the report's overrides" in issue.message and "not the spec's fault" in issue.message
    assert "experiment/bogus" in issue.message


def test_runs_dir_override_moves_the_store(tmp_path: Path) -> None:
    store = tmp_path / "elsewhere"
    composer = RowComposer(ROOT, "quickstart", [f"paths.root_dir={tmp_path}",
                                                f"paths.runs_dir={store}"])  # fmt: skip
    plan = plan_of(composer, "eval", [])
    assert plan.runs_dir == store
    assert plan.key == plan_of(RowComposer(ROOT, "quickstart", [f"paths.root_dir={tmp_path}"]),
                               "eval", []).key  # paths never enter a key  # fmt: skip
