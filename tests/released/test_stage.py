"""``released.checkpoint=PATH`` through the pipeline: a ``released`` stage keyed by the file's
content, ``stage=eval`` of a released model like a trained artifact, the window it brings, and
the refusals (a file of another kind than ``model=``, a training stage, a VAE on its own)."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest

from ci_config import ci_cfg
from meva import pipeline
from meva.released.stage import released_config, run_released_stage


def _plans(root: Path, stage: str, *overrides: str) -> dict[str, pipeline.StagePlan]:
    cfg = released_config(ci_cfg(root, stage, *overrides))
    return {p.stage: p for p in pipeline.plan_stages(cfg)}


def test_the_released_stage_is_keyed_by_the_files_content_and_replaces_training(
    files, tmp_path: Path
) -> None:
    plans = _plans(tmp_path, "eval", "model=meva", f"released.checkpoint={files['meva']}")
    assert list(plans) == ["released", "eval"]  # no vae, no video stage
    assert plans["eval"].upstream == {"released": plans["released"].key}
    assert plans["eval"].config["eval"]["window"] == 90  # the released MEVA's window
    copy = tmp_path / "elsewhere" / "renamed.pth.tar"
    copy.parent.mkdir()
    shutil.copy(files["vibe"], copy)
    original = _plans(tmp_path, "eval", "model=vibe", f"released.checkpoint={files['vibe']}")
    moved = _plans(tmp_path, "eval", "model=vibe", f"released.checkpoint={copy}")
    assert moved["released"].key == original["released"].key
    assert original["eval"].config["eval"]["window"] == 16  # VIBE's
    data = bytearray(copy.read_bytes())
    data[len(data) // 2] ^= 1  # one bit of one weight
    copy.write_bytes(bytes(data))
    changed = _plans(tmp_path, "eval", "model=vibe", f"released.checkpoint={copy}")
    assert changed["released"].key != original["released"].key
    vibe = _plans(tmp_path, "eval", "model=vibe", f"released.checkpoint={files['vibe']}",
                  "released.window=32")  # fmt: skip
    assert vibe["eval"].config["eval"]["window"] == 32


def test_eval_of_a_released_meva_scores_it_under_the_protocol(files, tmp_path: Path) -> None:
    cfg = ci_cfg(tmp_path, "eval", "model=meva", f"released.checkpoint={files['meva']}",
                 "video.feature_dim=2048")  # fmt: skip
    pipeline.run(cfg)
    plans = _plans(tmp_path, "eval", "model=meva", f"released.checkpoint={files['meva']}",
                   "video.feature_dim=2048")  # fmt: skip
    imported = json.loads((tmp_path / "runs" / "released" / plans["released"].key /
                           "metrics.json").read_text())  # fmt: skip
    assert imported["kind"] == "MEVA" and imported["file"] == "meva.pth.tar"
    assert imported["window"] == 90 and imported["ignored_body_keys"] == [
        "regressor.smpl.betas", "smpl.faces_tensor"]  # fmt: skip
    assert str(tmp_path) not in json.dumps(imported)  # no machine path
    metrics = json.loads((tmp_path / "runs" / "eval" / plans["eval"].key /
                          "metrics.json").read_text())  # fmt: skip
    assert metrics["recipe"].startswith("released MEVA checkpoint meva.pth.tar")
    assert metrics["optimized_metric"] is None and metrics["val"] == {}
    assert set(metrics["test"]) == {"wild", "studio"}
    assert all(m["mpjpe"] > 0 for m in metrics["test"].values())


def test_a_file_of_another_kind_than_the_runs_model_is_refused(files, tmp_path: Path) -> None:
    cfg = released_config(ci_cfg(tmp_path, "eval", "model=meva",
                                 f"released.checkpoint={files['vibe']}"))  # fmt: skip
    with pytest.raises(ValueError, match=r"is a VIBE checkpoint, but the run's model is meva; "
                       r"add model=vibe"):  # fmt: skip
        run_released_stage(cfg, tmp_path / "out")
    cfg = released_config(ci_cfg(tmp_path, "eval", "model=meva",
                                 f"released.checkpoint={files['vae']}"))  # fmt: skip
    with pytest.raises(ValueError, match=r"is a VAErecV2 \(a motion VAE\), not a video model"):
        run_released_stage(cfg, tmp_path / "out")
    cfg = released_config(ci_cfg(tmp_path, "eval", "model=vibe",
                                 f"released.checkpoint={files['vibe']}",
                                 f"released.vae={files['vae']}"))  # fmt: skip
    with pytest.raises(ValueError, match=r"only a MEVA checkpoint builds on a VAE"):
        run_released_stage(cfg, tmp_path / "out")


def test_a_released_model_is_never_trained(files, tmp_path: Path) -> None:
    with pytest.raises(ValueError, match=r"never trained; use stage=eval or stage=predict"):
        released_config(ci_cfg(tmp_path, "video", f"released.checkpoint={files['meva']}"))
    with pytest.raises(ValueError, match=r"released\.vae: .*give released\.checkpoint=PATH too"):
        released_config(ci_cfg(tmp_path, "eval", f"released.vae={files['vae']}"))
    with pytest.raises(FileNotFoundError, match=r"released\.checkpoint=.*missing\.pth\.tar"):
        _plans(tmp_path, "eval", f"released.checkpoint={tmp_path}/missing.pth.tar")
