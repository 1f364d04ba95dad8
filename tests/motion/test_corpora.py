"""Corpora: the name-pattern split, ``motion=bandai``, mixed corpora (``motion=mocap``), split
reports and the errors of empty splits. Tests over real data convert a handful of clips."""

from __future__ import annotations

import logging
from pathlib import Path

import numpy as np
import pytest
from hydra import compose, initialize_config_dir
from omegaconf import OmegaConf

from meva.motion.bvh import bvh_stem
from meva.motion.clip import MotionClip
from meva.motion.corpus import (
    SubjectSplit,
    corpus_files,
    describe_split,
    load_corpus,
    load_parts,
    part_weights,
)
from meva.plain_config import plain

ROOT = Path(__file__).resolve().parents[2]
CONF = ROOT / "conf"
DATA = ROOT / ".." / "shared" / "data"
needs_data = pytest.mark.skipif(
    not (DATA / "bandai_namco" / "dataset-2" / "data").is_dir()
    or not (DATA / "cmu_mocap" / "train").is_dir(),
    reason="../shared/data/bandai_namco or cmu_mocap is absent (real mocap clips)",
)
# A handful of Bandai clips (dataset-1 "bow", 15 styles × 1 take) for tests that convert.
FEW_BANDAI = "dataset-1/data/dataset-1_bow_*.bvh"


def _motion(*overrides: str) -> dict:
    with initialize_config_dir(str(CONF), version_base="1.3"):
        cfg = compose("config", overrides=[f"paths.data_dir={DATA}", *overrides])
    return plain(cfg.motion)


def _clip(frames: int, name: str) -> MotionClip:
    return MotionClip(np.zeros((frames, 24, 3)), np.zeros((frames, 3)), 30.0, "t", "s", name)


def test_the_name_split_assigns_by_glob_patterns_and_refuses_two_splits() -> None:
    rule = SubjectSplit(by="names", val=["a_*_x_*"], test=["b_*", "a_run_*"])
    assert [rule.assign(n) for n in ("a_walk_x_001", "b_walk_y_001", "a_walk_y_001")] == [
        "val", "test", "train",
    ]  # fmt: skip
    assert rule.unit == "name" and SubjectSplit(by="subjects").unit == "subject"
    with pytest.raises(ValueError, match=r"clip 'a_run_x_001' matches .* splits \['val', 'test'\]"):
        rule.assign("a_run_x_001")
    listed = SubjectSplit(by="names", train=["a_*"], val=["b_*"], test=[])
    assert [listed.assign(n) for n in ("a_1", "b_1", "c_1")] == ["train", "val", None]
    with pytest.raises(ValueError, match="expected 'subjects', 'hash' or 'names'"):
        SubjectSplit(by="styles")


@needs_data
def test_bandai_holds_out_whole_styles_of_both_datasets() -> None:
    """motion=bandai: val = style active, test = style feminine (every content and take), from
    the file names alone (nothing converted)."""
    motion = _motion("motion=bandai")
    rule = SubjectSplit(**motion["split"])
    [(_, _, files)] = corpus_files(motion)
    assert len(files) == 874 and all(f.name.endswith(".bvh.xz") for f in files)
    names = [bvh_stem(f) for f in files]
    splits = {s: [n for n in names if rule.assign(n) == s] for s in ("train", "val", "test")}
    assert {s: len(v) for s, v in splits.items()} == {"train": 652, "val": 111, "test": 111}
    for split, style in (("val", "active"), ("test", "feminine")):
        assert {n.split("_")[2] for n in splits[split]} == {style}
        assert {n.split("_")[0] for n in splits[split]} == {"dataset-1", "dataset-2"}
        assert len({n.split("_")[1] for n in splits[split]}) == 18  # 10 + 10 contents, 2 shared
    assert not {"active", "feminine"} & {n.split("_")[2] for n in splits["train"]}


@needs_data
def test_mocap_trains_on_bandai_and_cmu_and_holds_out_cmu_performers(tmp_path: Path) -> None:
    motion = _motion("motion=mocap", f"motion.corpora.bandai.corpus.pattern={FEW_BANDAI}")
    train = load_parts(motion, "train", tmp_path)
    assert [(p.name, p.share) for p in train] == [("bandai", 0.75), ("cmu", 0.25)]
    assert len(train[0].clips) == 15 and {c.name.split("_")[1] for c in train[0].clips} == {"bow"}
    val, test = load_parts(motion, "val", tmp_path), load_parts(motion, "test", tmp_path)
    assert [p.name for p in val] == [p.name for p in test] == ["cmu"]  # Bandai trains only
    subjects = {s: {c.subject for p in parts for c in p.clips}
                for s, parts in (("train", train[1:]), ("val", val), ("test", test))}  # fmt: skip
    assert subjects == {"train": {"3", "5", "6", "9", "10", "60", "61"},
                        "val": {"8", "12", "13"}, "test": {"2", "7", "16"}}  # fmt: skip
    assert "12_01_mb" in {c.name for c in val[0].clips}
    assert "16_01" in {c.name for c in test[0].clips}
    flat = load_corpus(motion, "train", tmp_path)
    assert [c.name for c in flat] == [c.name for p in train for c in p.clips]


@needs_data
def test_parallel_conversion_gives_the_clips_of_a_serial_one(tmp_path: Path) -> None:
    motion = _motion("motion=bandai", f"motion.pattern={FEW_BANDAI}", "motion.split.val=[]",
                     "motion.split.test=[]")  # fmt: skip
    serial = load_corpus(dict(motion, workers=1), "train", tmp_path / "a")
    parallel = load_corpus(dict(motion, workers=2), "train", tmp_path / "b")
    assert [c.name for c in serial] == [c.name for c in parallel] and len(serial) == 15
    for a, b in zip(serial, parallel, strict=True):
        np.testing.assert_array_equal(a.poses, b.poses)
    assert len(list((tmp_path / "b" / "bvh").glob("*.npz"))) == 15


@needs_data
def test_an_empty_split_names_the_split_and_the_corpus(tmp_path: Path) -> None:
    motion = _motion("motion=mocap")
    with pytest.raises(ValueError, match=r"motion=bandai .*split 'val' is empty"):
        load_corpus(motion["corpora"]["bandai"]["corpus"], "val", tmp_path, label="bandai")
    bad = OmegaConf.to_container(OmegaConf.create(motion))
    bad["corpora"]["cmu"]["splits"] = ["train"]
    with pytest.raises(ValueError, match=r"motion=mix: split 'test' is empty"):
        load_parts(bad, "test", tmp_path)


def test_a_mix_states_shares_that_sum_to_one_and_known_keys() -> None:
    synthetic = {"name": "synthetic", "seed": 0}
    mix = {"name": "mix", "corpora": {"a": {"corpus": synthetic, "share": 0.5, "splits": ["train"]},
                                      "b": {"corpus": synthetic, "share": 0.4,
                                            "splits": ["train", "val"]}}}  # fmt: skip
    with pytest.raises(ValueError, match=r"shares .* must sum to 1, got 0.9"):
        load_parts(mix, "train")
    mix["corpora"]["b"]["weight"] = 1
    with pytest.raises(ValueError, match=r"motion.corpora.b: unknown keys \['weight'\]"):
        load_parts(mix, "train")
    parts = [_clip(60, "x")], [_clip(30, "y"), _clip(30, "z")]
    from meva.motion.corpus import CorpusPart

    corpora = [CorpusPart("a", 0.6, parts[0]), CorpusPart("b", 0.4, parts[1])]
    assert part_weights(corpora, [2.0, 2.0]) == [0.3, 0.2, 0.2]
    assert part_weights(corpora[:1], [2.0]) is None


def test_each_split_reports_its_minutes_and_the_clips_it_skips(
    caplog: pytest.LogCaptureFixture,
) -> None:
    clips = [_clip(1800, "long"), _clip(25, "short"), _clip(90, "exact")]
    line = describe_split(clips, "mocap", "val", 90)
    assert line == ("motion=mocap split val: 3 clips, 1.1 min; 1 skipped, shorter than the "
                    "90-frame window: short (25 frames)")  # fmt: skip
    assert "none skipped" in describe_split(clips[:1], "mocap", "val", 90)
    with caplog.at_level(logging.INFO):
        load_corpus({"name": "synthetic", "seed": 0, "subjects_per_split": {"val": 1},
                     "clips_per_subject": 1, "seconds": 2.0}, "val")  # fmt: skip
    assert "split val: 1 clips, 60 frames" in caplog.text


@needs_data
def test_the_mocap_run_key_fingerprints_every_clip_and_leaves_out_workers_and_roots() -> None:
    from meva.pipeline import plan_stages

    motion = _motion("motion=mocap")
    files = {key: len(found) for key, _, found in corpus_files(motion)}
    assert files == {"motion.corpora.bandai.corpus.root": 874, "motion.corpora.cmu.corpus.root": 23}

    def key(*overrides: str) -> str:
        with initialize_config_dir(str(CONF), version_base="1.3"):
            cfg = compose("config", overrides=["stage=vae", f"paths.data_dir={DATA}", *overrides])
        [plan] = plan_stages(cfg)
        assert "root" not in plan.config["motion"]["corpora"]["bandai"]["corpus"]
        return plan.key

    base = key("motion=mocap")
    assert key("motion=mocap", "motion.corpora.bandai.corpus.workers=1") == base
    assert key("motion=mocap", "motion.corpora.cmu.share=0.3",
               "motion.corpora.bandai.share=0.7") != base  # fmt: skip
