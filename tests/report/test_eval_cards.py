"""The protocol card of an eval artifact's test sets counts its frames and sequences: from
``metrics.json``'s ``counts``, or ``per_sequence.json`` for artifacts evaluated before."""

from __future__ import annotations

from report_fixtures import CARD, eval_metrics, make_done, plan_of

from meva.report.results import lookup

COUNTS = {
    "wild": {"n_frames": 600, "n_sequences": 2},
    "studio": {"n_frames": 450, "n_sequences": 3},
}


def _per_sequence(artifact) -> None:
    artifact.write_json("per_sequence.json", {"wild": {"card": f"{CARD} | 7 frames, 1 sequences",
                                                       "per_sequence": {}}})  # fmt: skip


def test_cards_count_frames_from_metrics_json(composer) -> None:
    plan = plan_of(composer, "eval", [])
    make_done(plan, eval_metrics(1.0, 2.0, 3.0) | {"counts": COUNTS})  # no per_sequence.json
    assert lookup(plan).test_cards == {"wild": f"{CARD} | 600 frames, 2 sequences",
                                       "studio": f"{CARD} | 450 frames, 3 sequences"}  # fmt: skip


def test_cards_of_older_artifacts_come_from_per_sequence_json(composer) -> None:
    old, broken = plan_of(composer, "eval", [], 0), plan_of(composer, "eval", [], 1)
    make_done(old, eval_metrics(1.0, 2.0, 3.0), _per_sequence)
    bad = {"wild": {"n_frames": "600", "n_sequences": 2}}  # not a count: not trusted
    make_done(broken, eval_metrics(1.0, 2.0, 3.0) | {"counts": bad}, _per_sequence)
    for plan in (old, broken):
        assert lookup(plan).test_cards == {"wild": f"{CARD} | 7 frames, 1 sequences"}
