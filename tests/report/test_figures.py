"""Figures from eval artifacts: drawn when the artifact holds the curves, otherwise reported as not
available with the reason (never drawn from anything else). The arrays here are made by hand in
the eval stage's layout; tests/training/test_video_stage.py draws both figures from real eval
artifacts."""

from __future__ import annotations

import numpy as np
import pytest
from report_fixtures import ABLATIONS, eval_metrics, make_done, plan_of

from meva.report.figures import (
    COARSE_FINE_FILE,
    PER_FRAME_FILE,
    build_figure,
    plot_coarse_vs_fine,
)
from meva.report.results import lookup
from meva.report.specs import load_figure_specs

SPECS = {f.id: f for f in load_figure_specs(ABLATIONS / "figures.yaml")}


def _runs(composer, spec):
    return [plan_of(composer, "eval", list(r.overrides), spec.seed, r.id) for r in spec.rows]


def _savez(name: str, arrays: dict[str, np.ndarray]):
    def write(artifact) -> None:
        with artifact.open_atomic(name) as stream:
            np.savez(stream, **arrays)

    return write


def _png(path) -> bool:
    return path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_accel_over_time_is_drawn_from_per_frame_curves(composer, tmp_path) -> None:
    spec = SPECS["supp_fig1_accel_seams"]
    plans = _runs(composer, spec)
    rng = np.random.default_rng(0)
    for i, plan in enumerate(plans):
        curves = {"wild/wild/seq000/accel_error": rng.random(298) + i,
                  "wild/wild/seq001/accel_error": rng.random(148),
                  "studio/studio/seq000/accel_error": rng.random(298)}  # fmt: skip
        make_done(plan, eval_metrics(1.0, 2.0, 3.0), _savez(PER_FRAME_FILE, curves))
    outcome = build_figure(spec, [lookup(p) for p in plans], tmp_path / "reports")
    assert outcome.available, outcome.reason
    assert outcome.path == tmp_path / "reports" / "figures" / "supp_fig1_accel_seams.png"
    assert _png(outcome.path) and outcome.keys == tuple(p.key for p in plans)
    assert plans[0].cfg.eval.seam == "none"  # the paper's non-overlapping windows


def test_a_figure_is_not_available_until_its_file_and_runs_exist(composer, tmp_path) -> None:
    spec = SPECS["fig4_coarse_fine"]
    (plan,) = _runs(composer, spec)
    not_run = build_figure(spec, [lookup(plan)], tmp_path)
    assert not not_run.available and not_run.reason == "row 'meva' not run"
    assert not_run.commands == (plan.command,)
    make_done(plan, eval_metrics(1.0, 2.0, 3.0))
    no_file = build_figure(spec, [lookup(plan)], tmp_path)
    assert not no_file.available
    assert no_file.reason == (
        f"the eval artifact {plan.key} has no coarse_fine.npz: it was evaluated before the eval "
        "stage wrote coarse_fine.npz (or its model is not MEVA: only MEVA has a coarse VME "
        f"motion); delete eval/{plan.key} from the run store and rerun the row to re-evaluate it "
        "(the trained model is reused)"
    )


def test_coarse_vs_fine_is_drawn_and_a_stale_png_removed(composer, tmp_path) -> None:
    spec = SPECS["fig4_coarse_fine"]
    (plan,) = _runs(composer, spec)
    rng = np.random.default_rng(1)
    gt = rng.normal(size=(120, 14, 3)) * 0.1
    arrays = {"wild/wild/seq000/gt_joints": gt, "wild/wild/seq000/vme_joints": gt + 0.01,
              "wild/wild/seq000/mrr_joints": gt + 0.002}  # fmt: skip
    make_done(plan, eval_metrics(1.0, 2.0, 3.0), _savez(COARSE_FINE_FILE, arrays))
    outcome = build_figure(spec, [lookup(plan)], tmp_path)
    assert outcome.available and _png(outcome.path)
    plan_store = plan.runs_dir / "eval" / plan.key
    for child in sorted(plan_store.rglob("*"), reverse=True):
        child.unlink() if child.is_file() else child.rmdir()
    plan_store.rmdir()
    again = build_figure(spec, [lookup(plan)], tmp_path)
    assert not again.available and not outcome.path.exists()  # no figure the store no longer backs


def test_plot_coarse_vs_fine_checks_shapes(tmp_path) -> None:
    gt = np.zeros((10, 14, 3))
    with pytest.raises(ValueError, match=r"VME \(coarse\): expected \(T, 14, 3\)"):
        plot_coarse_vs_fine(gt, np.zeros((10, 24, 3)), gt, 6, tmp_path / "f.png", 30.0, "t", "j")
    with pytest.raises(ValueError, match="at least 3 frames"):
        short = np.zeros((2, 14, 3))
        plot_coarse_vs_fine(short, short, short, 6, tmp_path / "f.png", 30.0, "t", "j")
