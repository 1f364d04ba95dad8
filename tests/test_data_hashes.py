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

import pytest

from data_hashes import data_hashes

# The generated floats differ in the last bit between CPU classes, so each class has its own
# bit-exact hashes. "intel_avx512" was recorded on the Intel AVX-512 CI machines of
# 2026-12-18/19. "amd" was recorded on an AVX2-only AMD EPYC (2026-12-22) and reproduced exactly
# on an AVX-512 AMD EPYC (2026-12-24). So the split is the vendor's kernels, not the vector
# width; torch's ATEN_CPU_CAPABILITY does not change them either. Intel machines without
# AVX-512 have none recorded and skip.
CI_HASHES = {
    "intel_avx512": {
        "motion/train": "669a61fc7661a7f73fc3a763f9b81fca40e78fce7e93cb0e0f7a82e296f3152e",
        "motion/val": "6df30a0c33312fa3662f432ba440d09ea87f476eff66cd670d449d0aec04e037",
        "motion/test": "01a1b4dc39ee4125c1b566eec705407ee2a665c029aed14b765870d541c622f3",
        "video/train": "dadb20259d1cdd713894b493257ac7d6cf0db73beaa7e4f4b97110c80ff93fa0",
        "video/val": "b929500de9750c0fa25ead51584f5a8daf66fa48ccaa5735d3fae09f95bc8b65",
        "video/test": "f7944896caee2c2204251affff00c72dc0f2f52e95649093767fd76e6a35d97f",
    },
    "amd": {
        "motion/train": "b3ac86aeba9e1aa33e876ece4702d06ee2b5ebd902b8afb001049fb713630adb",
        "motion/val": "0717e2855dfa7e7650c3e03653ed1cca9475c5ce0e2757cd44a251b80633d234",
        "motion/test": "c0541d2d4db374178ca6b64d9257b7dd9b46b65b1bdb16c9d240979dd35dcc77",
        "video/train": "be364a9457b2982960cb2f01668139dc9eacb2cdfafa64de51f74278cd077002",
        "video/val": "71d3d570cbaec70f91aa234eb0753a0243cb5a140b30f6a671583c83d99a8e77",
        "video/test": "eb43f456e122bf9eaa1ef50475020f12d5c040e135d98b118b5330839e38f452",
    },
}


def _recorded_hashes() -> dict[str, str]:
    """This machine's CPU class's hashes (skips where none are recorded: say so, and record
    them with ``python tests/data_hashes.py experiment=ci`` from a commit whose data is known)."""
    cpuinfo = Path("/proc/cpuinfo")
    words = set(cpuinfo.read_text().split()) if cpuinfo.exists() else set()
    if "AuthenticAMD" in words:
        return CI_HASHES["amd"]
    if "GenuineIntel" in words and "avx512f" in words:
        return CI_HASHES["intel_avx512"]
    pytest.skip("no data hashes recorded for this CPU class (recorded: AMD, Intel with "
                "AVX-512; read from /proc/cpuinfo); the generated floats differ in the last bit "
                "between classes")  # fmt: skip


def test_ci_corpus_and_benchmark_match_the_recorded_hashes(tmp_path: Path) -> None:
    assert data_hashes(["experiment=ci"], tmp_path) == _recorded_hashes()


def test_the_hash_sees_a_change_in_the_data(tmp_path: Path) -> None:
    recorded = _recorded_hashes()
    changed = data_hashes(["experiment=ci", "motion.seed=1", "video.seed=1"], tmp_path)
    assert set(changed) == set(recorded)
    assert all(changed[k] != recorded[k] for k in recorded)
