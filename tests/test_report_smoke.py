"""CI smoke of the report, the whole path: ``python src/report.py run_missing=true`` runs two
rows of Table 4 at ``experiment=ci trainer=ci`` sizes through ``python src/run.py -m`` (the Hydra
launcher: one multirun ``+ablation=vme_only,no_pretrained_vae``), then writes the table; the
Markdown and CSV must hold finite values for both rows, the protocol card, the paper's column
and the keys."""

from __future__ import annotations

import csv
import io
import math
import subprocess
import sys
from pathlib import Path

from meva.store import RunStore

ROOT = Path(__file__).resolve().parents[1]
# The project's tiny preset: every stage in seconds, numbers meaningless (conf/experiment/ci.yaml).
TINY = ["experiment=ci", "trainer=ci"]
ROWS = {"vme_only": "MEVA-VME only", "no_pretrained_vae": "MEVA-without using pretrained VAE"}
PAPER = {"vme_only": (118.1, 73.7, 15.4), "no_pretrained_vae": (95.9, 59.7, 14.1)}


def test_report_runs_two_rows_and_writes_the_table(tmp_path: Path) -> None:
    out = tmp_path / "reports"
    argv = [sys.executable, str(ROOT / "src" / "report.py"), "run_missing=true",
            "tables=table4_meva_ablation", "figures=none", f"rows={','.join(ROWS)}",
            f"out_dir={out}", f"paths.root_dir={tmp_path}", *TINY]  # fmt: skip
    done = subprocess.run(argv, cwd=ROOT, capture_output=True, text=True, timeout=290)
    assert done.returncode == 0, done.stdout[-3000:] + done.stderr[-3000:]
    assert "run_missing: 2 runs in 1 multirun(s)" in done.stderr
    assert "Launching 2 jobs locally" in done.stdout + done.stderr  # through Hydra's launcher

    lines = list(csv.DictReader(io.StringIO((out / "table4_meva_ablation.csv").read_text())))
    store = RunStore(tmp_path / "runs")
    for row, paper in PAPER.items():
        cells = [line for line in lines if line["row_id"] == row]
        assert [c["metric"] for c in cells] == ["mpjpe", "pa_mpjpe", "accel_error"]
        for cell, paper_value in zip(cells, paper, strict=True):
            value = float(cell["ours_mean"])
            assert math.isfinite(value) and value > 0, cell
            assert (cell["n"], cell["status"], float(cell["paper"])) == ("1", "done", paper_value)
            metrics = store.artifact("eval", cell["keys"]).read_json("metrics.json")
            assert metrics["test"]["wild"][cell["metric"]] == value  # traced to its artifact
    meva = [line for line in lines if line["row_id"] == "meva"]
    assert {line["status"] for line in meva} == {"not run"}  # not asked for: marked, not faked

    md = (out / "table4_meva_ablation.md").read_text()
    for row, label in ROWS.items():
        line = next(line for line in md.splitlines() if line.startswith(f"| {label} |"))
        ours, paper = (cell.strip() for cell in line.strip("|").split("|")[1:3])
        assert all(math.isfinite(float(v)) for v in ours.split(" / ")), line
        assert paper == " / ".join(f"{v:.1f}" for v in PAPER[row])
        assert line.endswith("| 1/1 | done |")
    assert "| 3DPW: ours (wild) | 3DPW: paper |" in md
    card = next(line for line in md.splitlines() if line.startswith("- `wild: joints=common14"))
    assert "| pelvis=mid(2,3) | PA: pred→gt similarity | windows W=12 O=10 seam=cut |" in card
    assert card.endswith("| 80 frames, 2 sequences | recipe: paper losses (no latent matching)`")
    command = (
        f"python src/run.py -m experiment=ci stage=all paths.root_dir={tmp_path} trainer=ci seed=0"
    )
    assert command in md.splitlines()  # the exact command of the row not run (MEVA)
