"""The command line of ``src/report.py``: options, overrides for every row, launcher overrides."""

from __future__ import annotations

from pathlib import Path

import pytest
from report_fixtures import ROOT, report_cli


def test_options_overrides_and_launcher_are_told_apart() -> None:
    settings = report_cli.parse([
        "run_missing=true", "experiment=paper", "seeds=0,2",
        "tables=table2_sota,table4_meva_ablation", "figures=none", "rows=meva", "trainer=ci",
        "paths.runs_dir=/data/runs",
        "hydra/launcher=local_parallel", "hydra.launcher.n_jobs=4", "out_dir=build/reports",
    ])  # fmt: skip
    assert settings.run_missing and not settings.in_process
    assert (settings.experiment, settings.seeds) == ("paper", (0, 2))
    assert settings.tables == ("table2_sota", "table4_meva_ablation") and settings.figures == ()
    assert settings.rows == ("meva",)
    assert settings.overrides == ("trainer=ci", "paths.runs_dir=/data/runs")
    assert settings.launcher == ("hydra/launcher=local_parallel", "hydra.launcher.n_jobs=4")
    assert settings.out_dir == ROOT / "build" / "reports" and settings.root == ROOT
    # The page's command leaves out what only decides what runs first (and the launcher).
    assert settings.command.startswith("python src/report.py experiment=paper seeds=0,2")
    assert "hydra" not in settings.command and "run_missing" not in settings.command
    defaults = report_cli.parse([])
    assert (defaults.seeds, defaults.experiment, defaults.tables, defaults.figures) == (
        "first", "quickstart", None, None)  # fmt: skip
    assert report_cli.parse(["figures=all", "seeds=all"]).figures is None
    claims = [report_cli.parse([f"claims={v}"]).claims for v in ("auto", "all", "none", "a,b")]
    assert claims == ["auto", "all", (), ("a", "b")] and defaults.claims == "auto"


@pytest.mark.parametrize(
    ("word", "message"),
    [("seeds=a", "seeds=a: expected first, all, or ints"), ("seeds=1,1", "distinct ints"),
     ("run_missing=yes", "run_missing=yes: expected true or false"),
     ("+ablation", "expected key=value")],
)  # fmt: skip
def test_bad_words_are_refused_with_the_word(word, message) -> None:
    with pytest.raises(ValueError, match=message):
        report_cli.parse([word])


def test_main_exit_codes(tmp_path: Path, capsys) -> None:
    assert report_cli.main(["--help"]) == 0
    assert "run_missing=true" in capsys.readouterr().out
    assert report_cli.main(["tables=no_such_table"]) == 2
    assert report_cli.main([f"out_dir={tmp_path}", "tables=table4_meva_ablation", "figures=none",
                            f"paths.root_dir={tmp_path}"]) == 0  # fmt: skip
    assert "| MEVA | not run |" in (tmp_path / "table4_meva_ablation.md").read_text()
