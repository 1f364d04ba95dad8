"""Running the missing rows: which runs, grouped into which multiruns, and failures recorded by the
Hydra callback (subprocess jobs) or in process, then shown by the table."""

from __future__ import annotations

from pathlib import Path

from hydra.core.utils import JobReturn, JobStatus
from report_fixtures import ROOT, eval_metrics, make_done, plan_of

from meva.report import ReportSettings, generate
from meva.report.failures import FailureRecorder, failure_path, read_failure
from meva.report.results import lookup
from meva.report.runner import FAILURE_CALLBACK, group_plans, missing_plans


def test_missing_runs_are_grouped_into_few_multiruns(composer, tmp_path) -> None:
    rows = {"vme_only": ["+ablation=vme_only"],
            "no_pretrained_vae": ["+ablation=no_pretrained_vae"], "meva": []}  # fmt: skip
    plans = [plan_of(composer, "eval", o, s, r) for r, o in rows.items() for s in (0, 1)]
    plans += [
        plan_of(composer, "vae", o, 0, r)
        for r, o in {
            "no_aug": ["+ablation=no_aug"],
            "rr": ["+ablation=rr_only"],
            "full": [],
        }.items()
    ]
    plans += [plan_of(composer, "eval", ["+ablation=[vibe,slerp_filter]"], 0, "vibe_filter")]
    done = plans[4]  # meva, seed 0: already in the store
    make_done(done, eval_metrics(1.0, 2.0, 3.0))
    results = [lookup(p) for p in plans + plans[:2]]  # a run asked for by two tables
    chosen = missing_plans(results)
    # Each key once; the done run and the full-augmentation VAE (MEVA's eval runs train it) go.
    assert [p.key for p in chosen] == [p.key for p in plans if p not in (done, plans[8])]
    root = f"paths.root_dir={tmp_path}"
    commands = [g.command for g in group_plans(chosen)]
    assert commands == [
        f"python src/run.py -m experiment=quickstart stage=all {root} "
        "+ablation=vme_only,no_pretrained_vae seed=0,1",
        f"python src/run.py -m experiment=quickstart stage=all {root} seed=1",
        f"python src/run.py -m experiment=quickstart stage=vae {root} +ablation=no_aug,rr_only "
        "seed=0",
        f"python src/run.py -m experiment=quickstart stage=all {root} "
        "'+ablation=[vibe,slerp_filter]' seed=0",
    ]
    assert sum(len(g.plans) for g in group_plans(chosen)) == len(chosen) == 8


def test_the_callback_records_a_failed_jobs_error_for_its_unfinished_stages(composer) -> None:
    plan = plan_of(composer, "eval", ["+ablation=vme_only"])
    job = JobReturn(overrides=["+ablation=vme_only", "seed=0"], cfg=plan.cfg,
                    status=JobStatus.FAILED)  # fmt: skip
    job.return_value = RuntimeError("out of memory")
    FailureRecorder().on_job_end(config=plan.cfg, job_return=job)
    vae, video, eval_ = (plan.keys[s] for s in ("vae", "video", "eval"))
    assert read_failure(plan.runs_dir, "vae", vae)["reason"] == "RuntimeError: out of memory"
    assert read_failure(plan.runs_dir, "eval", eval_)["reason"] == (
        f"upstream vae {vae} failed: RuntimeError: out of memory")  # fmt: skip
    assert failure_path(plan.runs_dir, "video", video).is_file()
    result = lookup(plan)
    assert (result.state, result.reason) == ("failed", read_failure(plan.runs_dir, "eval",
                                                                    eval_)["reason"])  # fmt: skip
    ok = JobReturn(overrides=[], cfg=plan.cfg, status=JobStatus.COMPLETED)
    ok.return_value = None
    FailureRecorder().on_job_end(config=plan.cfg, job_return=ok)  # nothing to record, no error
    assert FAILURE_CALLBACK.endswith("=meva.report.failures.FailureRecorder")


def test_a_row_whose_run_fails_is_recorded_and_its_table_says_why(tmp_path: Path) -> None:
    """A real stage that fails (clips shorter than the VAE window), run in process."""
    settings = ReportSettings(
        root=ROOT, experiment="ci",
        overrides=(f"paths.root_dir={tmp_path}", "trainer=ci", "vae.model.window=500"),
        tables=("table1_vae_reconstruction",), figures=(), run_missing=True, in_process=True,
        out_dir=tmp_path / "reports",
    )  # fmt: skip
    summary = generate(settings)
    assert len(summary.run_errors) == 1 and "ValueError" in summary.run_errors[0]
    assert not summary.ok
    md = (tmp_path / "reports" / "table1_vae_reconstruction.md").read_text()
    assert "| Motion VAE | no counterpart | 72.7 / 52.3 / 8.9 | failed | 72.1 / 52.9 / 9.3 |" in md
    assert "| motion_vae | 0 | failed |" in md and "ValueError: " in md and "500" in md
    # The failure stays on record for the next report, which runs nothing new by itself.
    again = generate(ReportSettings(**{**settings.__dict__, "run_missing": False}))
    assert again.run_errors == () and "| motion_vae | 0 | failed |" in (
        tmp_path / "reports" / "table1_vae_reconstruction.md").read_text()  # fmt: skip


def test_run_missing_runs_the_own_corpus_and_the_figures_before_the_corpus_variants() -> None:
    """A build cut short completes whole corpora: the variants' plans come last, whatever the
    order of the specs."""
    from types import SimpleNamespace

    from meva.report.generate import _build_order

    specs = [SimpleNamespace(name="t1", variant=None), SimpleNamespace(name="t1_mocap",
             variant="mocap"), SimpleNamespace(name="t2", variant=None)]  # fmt: skip
    planned = {"t1": {"a": ["t1.a.0", "t1.a.1"], "b": ["t1.b.0"]},
               "t1_mocap": {"a": ["m.a.0"]}, "t2": {"c": ["t2.c.0"]}}  # fmt: skip
    order = _build_order(specs, planned, {"fig": ["fig.0"]})
    assert order == ["t1.a.0", "t1.a.1", "t1.b.0", "t2.c.0", "fig.0", "m.a.0"]
