"""CI smoke of the report, the whole path: ``python src/report.py run_missing=true`` runs two
rows of Table 4 (MEVA and VME-only) at two seeds at ``experiment=ci trainer=ci`` sizes through
``python src/run.py -m`` (the Hydra launcher: one seed sweep per row), then writes the table and
judges the two claims that read it. The table must hold mean ± std over n = 2 for both rows, the
protocol card, the paper's column and the keys; the claim on those rows must get a verdict from
its paired per-seed differences (traced to the artifacts), and the claim on the row not run must
be *not run*."""

from __future__ import annotations

import csv
import io
import math
import subprocess
import sys
from pathlib import Path

from meva.report.verdicts import combine, decide
from meva.store import RunStore

ROOT = Path(__file__).resolve().parents[1]
# The project's tiny preset: every stage in seconds, numbers meaningless (conf/experiment/ci.yaml).
TINY = ["experiment=ci", "trainer=ci"]
ROWS = {"meva": "MEVA", "vme_only": "MEVA-VME only"}
PAPER = {"meva": (86.9, 54.7, 11.6), "vme_only": (118.1, 73.7, 15.4)}
METRICS = ["mpjpe", "pa_mpjpe", "accel_error"]
T_975_1_DOF = 12.706204736174707  # Student t quantile 0.975 at n − 1 = 1


def _csv(path: Path) -> list[dict[str, str]]:
    return list(csv.DictReader(io.StringIO(path.read_text())))


def test_report_runs_two_rows_at_two_seeds_and_judges_their_claims(tmp_path: Path) -> None:
    out = tmp_path / "reports"
    argv = [sys.executable, str(ROOT / "src" / "report.py"), "run_missing=true",
            "tables=table4_meva_ablation", "figures=none", "claims=mrr_helps,pretrained_vae_helps",
            f"rows={','.join(ROWS)}", "seeds=0,1", f"out_dir={out}", f"paths.root_dir={tmp_path}",
            *TINY]  # fmt: skip
    done = subprocess.run(argv, cwd=ROOT, capture_output=True, text=True, timeout=400)
    assert done.returncode == 0, done.stdout[-3000:] + done.stderr[-3000:]
    assert "run_missing: 4 runs in 2 multirun(s)" in done.stderr
    assert "Launching 2 jobs locally" in done.stdout + done.stderr  # through Hydra's launcher

    lines = _csv(out / "table4_meva_ablation.csv")
    store = RunStore(tmp_path / "runs")
    per_seed: dict[tuple[str, str], dict[str, float]] = {}  # (row, metric) → seed → value
    for row, paper in PAPER.items():
        cells = [line for line in lines if line["row_id"] == row]
        assert [c["metric"] for c in cells] == METRICS
        for cell, paper_value in zip(cells, paper, strict=True):
            assert (cell["n"], cell["n_requested"], cell["status"]) == ("2", "2", "done")
            assert float(cell["paper"]) == paper_value and cell["seeds"] == "0;1"
            values = {}
            for seed, key in zip(cell["seeds"].split(";"), cell["keys"].split(";"), strict=True):
                metrics = store.artifact("eval", key).read_json("metrics.json")
                values[seed] = metrics["test"]["wild"][cell["metric"]]  # traced to its artifact
            assert float(cell["ours_mean"]) == sum(values.values()) / 2
            assert math.isfinite(float(cell["ours_std"]))  # two seeds: a sample std
            per_seed[(row, cell["metric"])] = values
    missing = [line for line in lines if line["row_id"] == "no_pretrained_vae"]
    assert {line["status"] for line in missing} == {"not run"}  # not asked for: marked, not faked

    md = (out / "table4_meva_ablation.md").read_text()
    for row, label in ROWS.items():
        line = next(line for line in md.splitlines() if line.startswith(f"| {label} |"))
        ours, paper = (cell.strip() for cell in line.strip("|").split("|")[1:3])
        assert all(" ± " in v and math.isfinite(float(v.split(" ± ")[1])) for v in ours.split(
            " / ")), line  # fmt: skip
        assert paper == " / ".join(f"{v:.1f}" for v in PAPER[row])
        assert line.endswith("| 2/2 | done |")
    assert "seeds requested: 0, 1." in md
    card = next(line for line in md.splitlines() if line.startswith("- `wild: joints=common14"))
    windows = "windows W=12 stride 8 (O=4) seam=cut"
    assert f"| pelvis=mid(2,3) | PA: pred→gt similarity | {windows} |" in card
    # the protocol card, with its frames and the training recipe
    assert card.endswith("| 80 frames, 2 sequences | recipe: paper losses (no latent matching)`")
    assert "% of accel terms across a window seam | 80 frames" in card  # the seam fraction
    command = (f"python src/run.py -m experiment=ci stage=all paths.root_dir={tmp_path} trainer=ci"
               " +ablation=no_pretrained_vae,vae_encoder_code seed=0,1")  # fmt: skip
    assert command in md.splitlines()  # the exact command of the rows not run, one sweep

    judged = _csv(out / "claims.csv")
    # Table 4's real-motion variant has no data under tmp_path: its claims are not run.
    real = [c for c in judged if c["corpus"].startswith("mocap: ")]
    assert real and {c["claim_verdict"] for c in real} == {"not run"}
    claims = {(c["claim"], c["part"]): c for c in judged if c not in real}
    assert sorted({claim for claim, _ in claims}) == ["mrr_helps", "pretrained_vae_helps"]
    verdicts = []
    for part, metric in enumerate(METRICS, 1):
        line = claims[("mrr_helps", str(part))]
        meva, vme = per_seed[("meva", metric)], per_seed[("vme_only", metric)]
        differences = [meva[s] - vme[s] for s in ("0", "1")]
        assert [float(q) for q in line["quantities"].split(";")] == differences
        half = T_975_1_DOF * abs(differences[0] - differences[1]) / 2
        low, high = float(line["ci_low"]), float(line["ci_high"])
        assert math.isclose(low, sum(differences) / 2 - half, rel_tol=1e-9, abs_tol=1e-9)
        assert math.isclose(high, sum(differences) / 2 + half, rel_tol=1e-9, abs_tol=1e-9)
        assert line["verdict"] == decide((low, high), 0.0, below=True)
        assert (line["n"], line["n_requested"], line["seeds"]) == ("2", "2", "0;1")
        verdicts.append(line["verdict"])
    assert claims[("mrr_helps", "1")]["claim_verdict"] == combine(verdicts) != "not run"
    never = claims[("pretrained_vae_helps", "1")]
    assert (never["claim_verdict"], never["reason"]) == (
        "not run",
        "row 'no_pretrained_vae': not run",
    )
    page = (out / "claims.md").read_text()
    assert f"| 2/2 | **{combine(verdicts)}** |" in page and "| 0/2 | **not run** |" in page
