"""The generated data stays bit-identical: the CI-size motion corpus and benchmark, per split.

A change that means to alter the generated data (a recalibration, a new generator feature)
updates these hashes in the same commit and says so; a refactoring must leave them alone. The
hashes were recorded before the house-keeping refactor (issue #19) and checked after it; the video
ones changed with the benchmark's calibration to SPIN (issue #15; with the old noise values and
``video.noise_reference_dim`` = D the old hashes come back exactly); the quickstart's are in
docs/synthetic.md. ``python tests/data_hashes.py experiment=ci`` prints them.
"""

from __future__ import annotations

from pathlib import Path

from data_hashes import data_hashes

CI_HASHES = {
    "motion/train": "669a61fc7661a7f73fc3a763f9b81fca40e78fce7e93cb0e0f7a82e296f3152e",
    "motion/val": "6df30a0c33312fa3662f432ba440d09ea87f476eff66cd670d449d0aec04e037",
    "motion/test": "01a1b4dc39ee4125c1b566eec705407ee2a665c029aed14b765870d541c622f3",
    "video/train": "dadb20259d1cdd713894b493257ac7d6cf0db73beaa7e4f4b97110c80ff93fa0",
    "video/val": "b929500de9750c0fa25ead51584f5a8daf66fa48ccaa5735d3fae09f95bc8b65",
    "video/test": "f7944896caee2c2204251affff00c72dc0f2f52e95649093767fd76e6a35d97f",
}


def test_ci_corpus_and_benchmark_match_the_recorded_hashes(tmp_path: Path) -> None:
    assert data_hashes(["experiment=ci"], tmp_path) == CI_HASHES


def test_the_hash_sees_a_change_in_the_data(tmp_path: Path) -> None:
    changed = data_hashes(["experiment=ci", "motion.seed=1", "video.seed=1"], tmp_path)
    assert set(changed) == set(CI_HASHES)
    assert all(changed[k] != CI_HASHES[k] for k in CI_HASHES)
