"""The results ledger end to end on real CI-size runs: the stage runs started by ``run_missing``
record themselves; with the run store deleted the report is rebuilt from the ledger alone, byte
for byte; a changed source marks rows stale (and ``rerun_stale`` recomputes them); ``verify``
recomputes a record from scratch; and the committed ``reports/`` rebuild from the committed
ledger. Plus the record format's pieces (arrays, their requests, paths, the metric comparison)
and its size: only a figure's run holds arrays."""

from __future__ import annotations

import dataclasses
import json
import shlex
import shutil
from pathlib import Path

import numpy as np
import pytest
from hydra.core.override_parser.overrides_parser import OverridesParser
from report_fixtures import ROOT, report_cli

from meva.report import ReportSettings, generate, staleness
from meva.report.compose import RowComposer
from meva.report.figure_arrays import array_request, requested_arrays
from meva.report.generate import _override
from meva.report.ledger import (
    LEDGER_DIR,
    Ledger,
    LedgerRecord,
    _decode_array,
    _dumps,
    _encode_array,
    check_no_paths,
    write_verification,
)
from meva.report.verify import ATOL, RTOL, compare_metrics, verify

TABLE4 = "table4_meva_ablation"
ROWS = ("meva", "vme_only")
FIGURE = "figures/fig4_coarse_fine.png"
# At CI sizes (40-frame test sequences): a record without arrays is its source fingerprint,
# config and metrics (10-17 KB); Fig. 4's run adds 3 arrays of (40, 14, 3) float32 (about 7 KB
# of text each). docs/report.md gives the quickstart sizes.
MAX_RECORD_BYTES = 20_000
MAX_FIGURE_RECORD_BYTES = 45_000


def _settings(root: Path, **options) -> ReportSettings:
    """Table 4's MEVA and VME-only rows, Fig. 4 and the claim on them, at CI sizes."""
    base = dict(root=ROOT, experiment="ci", overrides=(f"paths.root_dir={root}", "trainer=ci"),
                tables=(TABLE4,), figures=("fig4_coarse_fine",), claims=("mrr_helps",),
                rows=ROWS, out_dir=root / "reports", in_process=True)  # fmt: skip
    return ReportSettings(**{**base, **options})


def _outputs(out_dir: Path) -> dict[str, bytes]:
    """Every page, CSV and figure the report wrote (the ledger aside)."""
    return {p.relative_to(out_dir).as_posix(): p.read_bytes() for p in sorted(out_dir.rglob("*"))
            if p.is_file() and LEDGER_DIR not in p.relative_to(out_dir).parts}  # fmt: skip


@pytest.fixture(scope="module")
def built(tmp_path_factory) -> Path:
    """A root whose store and ledger hold Table 4's two rows, run in process (vae, 2 video
    models, 2 evaluations), and the report built from them."""
    root = tmp_path_factory.mktemp("ledger")
    summary = generate(_settings(root, run_missing=True))
    assert summary.run_errors == (), summary.run_errors
    return root


def _copy(built: Path, tmp_path: Path) -> Path:
    root = tmp_path / "root"
    shutil.copytree(built, root)
    return root


def test_every_computed_stage_recorded_itself_without_machine_paths(built: Path) -> None:
    ledger = Ledger(built / "reports" / LEDGER_DIR)
    records = list(ledger)
    assert sorted(r.stage for r in records) == ["eval", "eval", "vae", "video", "video"]
    for record in records:
        text = record.path.read_text()
        assert str(built) not in text and str(Path.home()) not in text
        check_no_paths(record.data)
        stored = built / "runs" / record.stage / record.key
        assert record.metrics == json.loads((stored / "metrics.json").read_text())
        assert record.path.parent == ledger.root / record.stage / record.key
        provenance = record.provenance
        assert provenance["precision"] in ("fp32", "bf16-mixed") and provenance["torch"]
        assert provenance["cpu_class"] and provenance["wall_time_s"] > 0 and provenance["threads"]
        entry = "meva/training/" + {"vae": "vae", "video": "video", "eval": "eval"}[
            record.stage] + "_stage.py"  # fmt: skip
        assert entry in record.source
    # Only Fig. 4's run (MEVA, seed 0) holds arrays: the three of the one sequence it draws
    # (the longest) of its test set, exact; the VME-only run holds none.
    settings = _settings(built)
    figure_key = RowComposer(ROOT, "ci", settings.overrides).plan("eval", "meva", [], 0, "f").key
    (meva,) = [r for r in records if r.key == figure_key]
    (vme_only,) = [r for r in records if r.stage == "eval" and r is not meva]
    stored = np.load(built / "runs" / "eval" / meva.key / "coarse_fine.npz")
    recorded = meva.arrays("coarse_fine.npz")
    for name, array in recorded.items():
        assert array.dtype == stored[name].dtype
        np.testing.assert_array_equal(array, stored[name])  # exact, NaN included
    assert sorted({k.split("/")[0] for k in recorded}) == ["wild"]
    assert len(recorded) == 3 and len(stored.files) > 6
    assert meva.data["arrays_requested"] == {"coarse_fine.npz": ["wild"]}
    assert meva.arrays("per_frame.npz") is None and not meva.holds_arrays("per_frame.npz", "wild")
    assert vme_only.data["arrays"] == {} and vme_only.arrays("coarse_fine.npz") is None
    sizes = {r.path.stat().st_size: r for r in records}
    assert max(s for s, r in sizes.items() if r is not meva) <= MAX_RECORD_BYTES, sizes
    assert meva.path.stat().st_size <= MAX_FIGURE_RECORD_BYTES


def test_a_fresh_clone_rebuilds_the_report_byte_identically_from_the_ledger(built: Path) -> None:
    out = built / "reports"
    first = _outputs(out)
    assert {f"{TABLE4}.md", f"{TABLE4}.csv", "claims.md", "figures/fig4_coarse_fine.png"} <= set(
        first)  # fmt: skip
    moved = built / "runs-moved"
    (built / "runs").rename(moved)  # no run store
    try:
        for path in out.rglob("*"):
            if path.is_file() and LEDGER_DIR not in path.relative_to(out).parts:
                path.unlink()
        summary = generate(_settings(built))
        assert all(r.record is not None for t in summary.tables for row in t.rows
                   for r in row.results if r.done)  # fmt: skip
        assert _outputs(out) == first
        assert "| MEVA | " in first[f"{TABLE4}.md"].decode() and "| 1/1 | done |" in first[
            f"{TABLE4}.md"].decode()  # fmt: skip
    finally:
        moved.rename(built / "runs")


def test_a_changed_source_marks_rows_stale_and_rerun_stale_recomputes(
    built: Path, tmp_path: Path, monkeypatch
) -> None:
    root = _copy(built, tmp_path)
    src = tmp_path / "src"
    shutil.copytree(ROOT / "src" / "meva", src / "meva",
                    ignore=shutil.ignore_patterns("__pycache__"))  # fmt: skip
    with (src / "meva/training/eval_stage.py").open("a") as stream:
        stream.write("\n# an edit after the runs\n")
    monkeypatch.setattr(staleness, "SRC", src.resolve())
    generate(_settings(root))
    md = (root / "reports" / f"{TABLE4}.md").read_text()
    assert "| MEVA (stale) | " in md and "| MEVA-VME only (stale) | " in md
    assert "stale: changed since it ran: meva/training/eval_stage.py" in md
    claims = (root / "reports" / "claims.md").read_text()
    assert "(2 stale)" in claims and "every paired run is stale" in claims
    assert "Stale runs read, per claim: `mrr_helps`" in claims

    summary = generate(_settings(root, rerun_stale=True))
    assert summary.run_errors == ()
    ledger = Ledger(root / "reports" / LEDGER_DIR)
    by_stage = {s: [len(ledger.records(r.stage, r.key)) for r in ledger if r.stage == s]
                for s in ("vae", "video", "eval")}  # fmt: skip
    # eval_stage.py is in the closure of the video stage (which evaluates) and of eval: both
    # recomputed, the VAE reused.
    assert by_stage == {"vae": [1], "video": [2, 2], "eval": [2, 2]}
    md = (root / "reports" / f"{TABLE4}.md").read_text()
    assert "(stale)" not in md and "| MEVA | " in md


def test_verify_recomputes_a_record_from_scratch(built: Path, tmp_path: Path) -> None:
    root = _copy(built, tmp_path)
    settings = _settings(root)
    ledger = Ledger(root / "reports" / LEDGER_DIR)
    record = next(r for r in ledger if r.stage == "eval" and r.metrics["model"] == "meva"
                  and r.arrays("coarse_fine.npz") is not None)  # fmt: skip
    outcome = verify(settings, record.key, scratch=tmp_path)
    assert outcome.reproduced, outcome.outcome["differences"]
    assert outcome.outcome["comparison"] == "identical"  # same machine: the same floats
    assert outcome.path.parent == record.path.parent and record.path.is_file()
    assert not list(tmp_path.glob("meva-verify-*"))  # the scratch store is gone
    with pytest.raises(ValueError, match="no record of it in the ledger"):
        verify(settings, "eval-0000000000000000")
    # A verification that failed flags the row (the outcome file is what verify writes).
    failed = {**outcome.outcome, "outcome": "not reproduced", "summary": "identical: 1 differ"}
    write_verification(ledger.root, record, {**failed, "verified_at": "2030-01-01T00:00:00+00:00"})
    generate(_settings(root))
    md = (root / "reports" / f"{TABLE4}.md").read_text()
    assert "(not reproduced)" in md and f"eval {record.key} did not reproduce" in md


def test_the_committed_reports_rebuild_from_the_committed_ledger(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Pages whose every row has a record in ``reports/ledger/`` rebuild byte for byte (with no
    run store: a clone of the project without ``runs/``; ``MEVA_ROOT`` points the rows' run
    store there, so a checkout's own ``runs/`` is not read)."""
    committed = ROOT / "reports"
    if not any(Ledger(committed / LEDGER_DIR)):
        pytest.skip(
            "reports/ledger/ holds no record yet: the committed pages were built from runs "
            "that no longer exist; the next full build records every row (issue #28)"
        )
    root = tmp_path / "clone"
    root.mkdir()
    for name in ("conf", "ablations"):
        (root / name).symlink_to(ROOT / name)
    shutil.copytree(committed / LEDGER_DIR, root / "reports" / LEDGER_DIR)
    # The command the index shows, read as src/report.py reads it (its seeds, and config
    # overrides such as precision=fp32, which pins the keys on every CPU class), run in the clone.
    built = (committed / "README.md").read_text().split("Built with `")[1].split("`")[0]
    settings = report_cli.parse(shlex.split(built)[2:])
    assert settings.command == built
    monkeypatch.setenv("MEVA_ROOT", str(root))
    monkeypatch.setenv("MEVA_DATA_ROOT", str(ROOT / ".." / "shared" / "data"))
    summary = generate(dataclasses.replace(settings, root=root))
    compared, left_out = 0, []
    for table in summary.tables:
        # A page is the ledger's when each of its runs is read from a record or is `not run`
        # (a seed no session has built yet: no run store says so), and its rows without runs
        # have no data for this corpus (the released checkpoints on the built-in benchmark).
        results = [r for row in table.rows for r in row.results]
        issues = [i for row in table.rows for i in row.issues]
        if (
            not any(r.record is not None for r in results)
            or not all(r.record is not None or r.state == "not run" for r in results)
            or not all(i.no_data for i in issues)
        ):
            left_out.append((table.spec.name, results, issues))
            continue
        for suffix in (".md", ".csv"):
            name = f"{table.spec.name}{suffix}"
            assert (root / "reports" / name).read_bytes() == (committed / name).read_bytes(), name
            compared += 1
    if not compared:
        pytest.skip("no committed page has a ledger record for every row yet")
    # Only a page none of whose rows can be planned here, for want of the data they read (the
    # real-motion variants without ../shared/data), may be left out.
    unexplained = [name for name, results, issues in left_out
                   if results or not all(i.no_data for i in issues)]  # fmt: skip
    assert not unexplained, f"committed pages not compared: {unexplained}"


def test_a_figure_run_without_its_arrays_is_explained_and_rerun(built: Path, tmp_path) -> None:
    """A record written when its run was no figure's (figures.yaml changed since) holds no
    arrays: the figure says so, and ``run_missing`` reruns the eval, which records them."""
    root = _copy(built, tmp_path)
    ledger = Ledger(root / "reports" / LEDGER_DIR)
    record = next(r for r in ledger if r.arrays("coarse_fine.npz") is not None)
    shutil.rmtree(root / "runs" / "eval" / record.key)  # read from the ledger (video: the store)
    plain = {**record.data, "arrays_requested": {}, "arrays": {}}
    record.path.write_text(_dumps(plain))
    summary = generate(_settings(root))
    (outcome,) = summary.figures
    assert not outcome.available and not (root / "reports" / FIGURE).exists()
    assert f"ledger record {record.run_id} of eval {record.key} holds no coarse_fine.npz " \
           "arrays of wild" in outcome.reason  # fmt: skip
    summary = generate(_settings(root, run_missing=True))
    assert summary.run_errors == () and summary.figures[0].available
    ledger = Ledger(root / "reports" / LEDGER_DIR)
    assert len(ledger.records("eval", record.key)) == 2
    assert ledger.latest("eval", record.key).holds_arrays("coarse_fine.npz", "wild")
    assert (root / "reports" / FIGURE).read_bytes() == (built / "reports" / FIGURE).read_bytes()


def test_array_requests_name_a_key_file_and_test_set() -> None:
    requests = [array_request("eval-a", "coarse_fine.npz", "wild"),
                array_request("eval-a", "coarse_fine.npz", "3dpw"),
                array_request("eval-a", "per_frame.npz", "wild"),
                array_request("eval-b", "per_frame.npz", "studio")]  # fmt: skip
    assert requests[0] == "eval-a:coarse_fine.npz:wild"
    assert requested_arrays(requests, "eval-a") == {"coarse_fine.npz": ("3dpw", "wild"),
                                                    "per_frame.npz": ("wild",)}  # fmt: skip
    assert requested_arrays(requests, "eval-c") == {}
    # The multiruns get them as one Hydra list override (the same for every seed).
    (parsed,) = OverridesParser.create().parse_overrides([_override("ledger_arrays", requests)])
    assert parsed.value() == requests
    with pytest.raises(ValueError, match="is no figure file"):
        array_request("eval-a", "metrics.json", "wild")
    with pytest.raises(ValueError, match="ledger_arrays entry 'eval-a:wild'"):
        requested_arrays(["eval-a:wild"], "eval-a")
    asked = LedgerRecord(Path("r.json"), {"arrays_requested": {"per_frame.npz": ["wild"]},
                                          "arrays": {}})  # fmt: skip
    assert asked.holds_arrays("per_frame.npz", "wild")
    assert not asked.holds_arrays("per_frame.npz", "studio")
    assert not asked.holds_arrays("coarse_fine.npz", "wild")
    # Schema 1 recorded every test set of every figure file its artifact had.
    assert LedgerRecord(Path("r.json"), {"arrays": {}}).holds_arrays("per_frame.npz", "wild")


def test_arrays_round_trip_exactly_and_paths_are_refused() -> None:
    rng = np.random.default_rng(0)
    joints = rng.normal(size=(300, 14, 3)).astype(np.float32)
    joints[5:9] = np.nan  # the frames the protocol excludes
    payload = np.array([1.0, -np.inf, np.inf], dtype=np.float64)
    payload.view(np.uint64)[0] = 0x7FF8_0000_DEAD_BEEF  # a NaN with a payload: kept, bit for bit
    for array in (np.array([[1.5, np.nan], [np.float32(0.1), -2.0]], dtype=np.float32),
                  np.arange(6, dtype=np.float64).reshape(3, 2) / 7, np.arange(4), joints,
                  payload, np.float32(2.5) * np.ones(()), np.zeros((0, 14, 3), np.float32),
                  np.array([True, False]), np.arange(5, dtype=">f4")):  # fmt: skip
        for back in (_decode_array(json.loads(json.dumps(_encode_array(array)))),
                     _decode_array(json.loads(_dumps({"arrays": {"f": {"k": _encode_array(
                         array)}}}))["arrays"]["f"]["k"])):  # fmt: skip
            assert back.dtype == array.dtype.newbyteorder("<") and back.shape == array.shape
            np.testing.assert_array_equal(back, array)
            assert back.tobytes() == array.astype(back.dtype).tobytes()  # exact, NaNs included
    # Byte planes compress: 300 frames of float32 joints in under 4/3 of their raw bytes.
    assert len(_encode_array(joints)["data"]) < joints.nbytes * 4 / 3
    # A schema-1 record's arrays (values as JSON text, NaN null) still read back.
    old = {"dtype": "<f4", "shape": [2, 2], "data": "[1.5,null,0.1,-2.0]"}
    np.testing.assert_array_equal(_decode_array(old), np.array([[1.5, np.nan], [0.1, -2.0]],
                                                               dtype=np.float32))  # fmt: skip
    with pytest.raises(ValueError, match="unknown array encoding 'gzip'"):
        _decode_array({**old, "encoding": "gzip"})
    check_no_paths({"a": ["mm/frame^2", "checkpoints/best.ckpt", "wild/wild/seq000/mpjpe"]})
    with pytest.raises(ValueError, match=r"record\.config\.data\[1\]: '/home/x/data'"):
        check_no_paths({"config": {"data": ["ok", "/home/x/data"]}})


def test_metrics_compare_exactly_or_within_the_stated_tolerance() -> None:
    recorded = {"test": {"wild": {"mpjpe": 100.0, "n": 80, "card": "fp32"}}, "eval_seconds": 3.0}
    same = {"test": {"wild": {"mpjpe": 100.0, "n": 80, "card": "fp32"}}, "eval_seconds": 9.0}
    assert compare_metrics(recorded, same, exact=True) == []  # timings are not compared
    near = {"test": {"wild": {"mpjpe": 100.0 + ATOL + RTOL * 100.0 - 1e-9, "n": 80,
                              "card": "bf16"}}}  # fmt: skip
    assert compare_metrics(recorded, near, exact=True) == [
        "test.wild.card: recorded 'fp32', recomputed 'bf16'",
        "test.wild.mpjpe: recorded 100.0, recomputed 110.999999999"]  # fmt: skip
    assert compare_metrics(recorded, near, exact=False) == []
    far = {"test": {"wild": {"mpjpe": 112.0, "n": 81, "card": "fp32"}}}
    assert compare_metrics(recorded, far, exact=False) == [
        "test.wild.mpjpe: recorded 100.0, recomputed 112.0 (beyond 1 + 10% of the recorded value)",
        "test.wild.n: recorded 80, recomputed 81 (integers: exact)"]  # fmt: skip
    assert compare_metrics(recorded, {}, exact=False)[0] == "test.wild.card: only in the record"


def test_settings_keep_the_ledger_options() -> None:
    fields = {f.name for f in dataclasses.fields(ReportSettings)}
    assert {"rerun_stale", "source_dir"} <= fields
