"""The vae stage end to end at tiny sizes: training, checkpoints, resume, metrics, bad input."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import torch
from hydra import compose, initialize_config_dir
from omegaconf import OmegaConf

from meva.motion.clip import MotionClip
from meva.motion.corpus import CorpusPart
from meva.training import vae_stage
from meva.training.vae_module import check_checkpoint_architecture

pytestmark = [
    pytest.mark.filterwarnings("ignore:Checkpoint directory .* exists and is not empty"),
    pytest.mark.filterwarnings("ignore:Experiment logs directory .* exists and is not empty"),
]
CONF = Path(__file__).resolve().parents[2] / "conf"
TINY = [
    "trainer=ci", "augment=none", "vae.model.window=12", "vae.model.latent_dim=4",
    "vae.model.encoder_hidden=8", "vae.model.decoder_hidden=8", "vae.model.mlp_hidden=[16]",
    "vae.model.init_mlp_hidden=[8]", "vae.train.batch_size=8", "vae.train.epoch_size=16",
    "vae.train.max_epochs=2", "vae.train.check_val_every_n_epoch=1", "vae.train.val_windows=4",
    "vae.eval.pca_windows=32", "vae.optim.lr=1e-3",
]  # fmt: skip


def _clip(frames: int, seed: int, nan: bool = False) -> MotionClip:
    rng = np.random.default_rng(seed)
    t = np.arange(frames)[:, None, None] / 30.0
    amp, freq, phase = rng.uniform(0.1, 0.5, (3, 1, 24, 3))
    poses = amp * np.sin(2 * np.pi * (0.5 + freq) * t + 6 * phase)
    return MotionClip(poses=poses, trans=np.zeros((frames, 3)), fps=30.0, source="test",
                      subject=f"s{seed}", name=f"c{seed}")  # fmt: skip


def _cfg(tmp_path: Path, *overrides: str):
    with initialize_config_dir(str(CONF), version_base="1.3"):
        return compose("config", overrides=[*TINY, f"paths.root_dir={tmp_path}", *overrides])


@pytest.fixture
def corpus(monkeypatch: pytest.MonkeyPatch) -> dict[str, list[MotionClip]]:
    clips = {"train": [_clip(40, i) for i in range(4)], "val": [_clip(30, 10)],
             "test": [_clip(30, 11), _clip(24, 12)]}  # fmt: skip
    monkeypatch.setattr(vae_stage, "load_corpus", lambda motion, split, cache: clips[split])
    monkeypatch.setattr(
        vae_stage,
        "load_parts",
        lambda motion, split, cache: [CorpusPart("test", 1.0, clips[split])],
    )
    return clips


def _weights(path: Path) -> dict[str, torch.Tensor]:
    return torch.load(path, map_location="cpu", weights_only=True)["state_dict"]


def test_stage_trains_checkpoints_and_writes_metrics(tmp_path: Path, corpus) -> None:
    out = tmp_path / "run"
    metrics = vae_stage.run_vae_stage(_cfg(tmp_path), out, resume=True)
    for name in ("last.ckpt", "best.ckpt", "metrics.json", "metrics.md", "logs/metrics.csv"):
        assert (out / name).is_file(), name
    assert any((out / "tb").iterdir())
    stored = json.loads((out / "metrics.json").read_text())
    assert stored["global_step"] == 4  # 2 epochs × ceil(16 / 8)
    for split, windows in (("val", 2), ("test", 4)):
        res = stored["splits"][split]
        assert res["windows"] == windows
        for method in ("vae", "static_oracle", "pca"):
            assert res[method]["mpjpe"] > 0 and np.isfinite(res[method]["pa_mpjpe"])
        assert res["static_oracle"]["accel"] < 1e-2 < res["ground_truth"]["accel"]
    assert metrics["optimized_metric"] == stored["splits"]["test"]["vae"]["mpjpe"]
    csv = (out / "logs/metrics.csv").read_text().splitlines()[0]
    for column in ("train/loss", "train/kld", "train/lr", "val/mse", "train/grad_norm"):
        assert column in csv


def test_resume_continues_from_last(tmp_path: Path, corpus) -> None:
    straight, resumed = tmp_path / "straight", tmp_path / "resumed"
    vae_stage.run_vae_stage(_cfg(tmp_path), straight, resume=False)
    vae_stage.run_vae_stage(_cfg(tmp_path, "vae.train.max_epochs=1"), resumed, resume=False)
    one_epoch = _weights(resumed / "last.ckpt")
    metrics = vae_stage.run_vae_stage(_cfg(tmp_path), resumed, resume=True)
    assert metrics["global_step"] == 4
    a, b = _weights(straight / "last.ckpt"), _weights(resumed / "last.ckpt")
    for key in a:
        torch.testing.assert_close(a[key], b[key], msg=key)  # same as uninterrupted training
    assert any(not torch.equal(one_epoch[k], b[k]) for k in b)  # and it did train further


def test_checkpoint_from_the_other_architecture_is_refused(tmp_path: Path, corpus) -> None:
    out = tmp_path / "run"
    vae_stage.run_vae_stage(_cfg(tmp_path, "vae.train.max_epochs=1"), out, resume=False)
    v1 = _cfg(tmp_path, "vae=vae_v1", *TINY)
    with pytest.raises(ValueError, match="another VAE architecture: initial_frame"):
        vae_stage.run_vae_stage(v1, out, resume=True)
    with pytest.raises(ValueError, match="latent_dim: 4 in the checkpoint, 6 in the config"):
        check_checkpoint_architecture(str(out / "last.ckpt"), {"latent_dim": 6})
    (tmp_path / "junk.ckpt").write_bytes(b"not a checkpoint")
    with pytest.raises(ValueError, match="not a readable checkpoint"):
        check_checkpoint_architecture(str(tmp_path / "junk.ckpt"), {})


def test_corpus_without_a_window_long_clip_fails_early(tmp_path: Path, corpus) -> None:
    corpus["train"][:] = [_clip(11, i) for i in range(3)]
    with pytest.raises(ValueError, match=r"split train: no clip is as long as the VAE window"):
        vae_stage.run_vae_stage(_cfg(tmp_path), tmp_path / "run", resume=False)
    assert not (tmp_path / "run" / "last.ckpt").exists()


def test_nan_poses_are_refused_when_the_clip_is_built() -> None:
    poses = np.zeros((20, 24, 3))
    poses[3, 4, 1] = np.nan
    with pytest.raises(ValueError, match="NaN or infinite"):
        MotionClip(poses=poses, trans=np.zeros((20, 3)), fps=30.0, source="t", subject="s",
                   name="bad")  # fmt: skip


def test_init_from_starts_from_a_checkpoint_of_the_same_architecture(tmp_path: Path, corpus):
    base = tmp_path / "base"
    vae_stage.run_vae_stage(_cfg(tmp_path, "vae.train.max_epochs=1"), base, resume=False)
    start = _weights(base / "last.ckpt")
    tuned = tmp_path / "tuned"
    # lr 1e-12: one epoch of fine-tuning cannot move the weights visibly, so what is saved
    # shows where training started.
    cfg = _cfg(tmp_path, "vae.train.max_epochs=1", "vae.optim.lr=1e-12",
               f"vae.train.init_from={base / 'last.ckpt'}")  # fmt: skip
    vae_stage.run_vae_stage(cfg, tuned, resume=False)
    after = _weights(tuned / "last.ckpt")
    for key in start:
        torch.testing.assert_close(after[key], start[key], rtol=0, atol=1e-8, msg=key)
    wrong = _cfg(tmp_path, "vae.model.latent_dim=5", f"vae.train.init_from={base / 'last.ckpt'}")
    with pytest.raises(ValueError, match="latent_dim: 4 in the checkpoint, 5 in the config"):
        vae_stage.run_vae_stage(wrong, tmp_path / "wrong", resume=False)


def test_pca_reference_does_not_depend_on_the_training_budget(tmp_path: Path, corpus) -> None:
    # The PCA is fitted on epoch 0's training windows however long the VAE trained; it used to
    # take the last epoch's, so the same data gave a different reference at another budget.
    short = vae_stage.run_vae_stage(_cfg(tmp_path, "vae.train.max_epochs=1"), tmp_path / "a",
                                    resume=False)  # fmt: skip
    long = vae_stage.run_vae_stage(_cfg(tmp_path, "vae.train.max_epochs=3"), tmp_path / "b",
                                   resume=False)  # fmt: skip
    assert long["global_step"] == 3 * short["global_step"]
    for split in ("val", "test"):
        assert short["splits"][split]["pca"] == long["splits"][split]["pca"], split
        assert short["splits"][split]["vae"] != long["splits"][split]["vae"], split  # trained on


def test_held_out_split_without_a_window_long_clip_fails_early(tmp_path: Path, corpus) -> None:
    corpus["test"][:] = [_clip(11, 20), _clip(7, 21)]
    expected = (r"split test: no clip is as long as the VAE window vae\.model\.window = 12 "
                r"frames \(the longest of 2 clips has 11\)")  # fmt: skip
    with pytest.raises(ValueError, match=expected):
        vae_stage.run_vae_stage(_cfg(tmp_path), tmp_path / "run", resume=False)
    assert not (tmp_path / "run" / "last.ckpt").exists()


def _not_a_vae_checkpoint(tmp_path: Path) -> dict[str, Path]:
    junk = tmp_path / "junk.ckpt"
    junk.write_bytes(b"not a checkpoint")
    plain = tmp_path / "plain.pt"  # weights without the VAE's hyper-parameters (a video model)
    torch.save({"state_dict": {"w": torch.zeros(2)}, "format": "other"}, plain)
    return {"not a readable checkpoint": junk, "no VAE hyper-parameters": plain,
            "no checkpoint file": tmp_path / "missing.ckpt"}  # fmt: skip


def test_init_from_a_file_that_is_no_vae_checkpoint_fails_before_any_data(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setattr(vae_stage, "load_corpus", lambda *a: pytest.fail("read data first"))
    monkeypatch.setattr(vae_stage, "load_parts", lambda *a: pytest.fail("read data first"))
    for message, path in _not_a_vae_checkpoint(tmp_path).items():
        cfg = _cfg(tmp_path, f"vae.train.init_from={path}")
        with pytest.raises((ValueError, FileNotFoundError), match=message):
            vae_stage.run_vae_stage(cfg, tmp_path / "run", resume=False)
    assert not (tmp_path / "run" / "last.ckpt").exists()


def test_video_loader_refuses_a_vae_of_the_other_variant_and_non_vae_files(
    tmp_path: Path, corpus
) -> None:
    from meva.training.video_stage import load_pretrained_vae

    out = tmp_path / "v2"
    vae_stage.run_vae_stage(_cfg(tmp_path, "vae.train.max_epochs=1"), out, resume=False)
    v1 = _cfg(tmp_path, "vae=vae_v1", *TINY)  # VAErec: the decoder is given the first frame
    with pytest.raises(ValueError, match="another VAE architecture: initial_frame: 'predicted' in "
                       "the checkpoint, 'given' in the config"):  # fmt: skip
        load_pretrained_vae(out / "best.ckpt", v1.vae.model)
    vae, built = load_pretrained_vae(out / "best.ckpt", _cfg(tmp_path).vae.model)
    assert vae.initial_frame == "predicted" and built["latent_dim"] == 4
    for message, path in _not_a_vae_checkpoint(tmp_path).items():
        if message == "no checkpoint file":
            message = "does not exist"  # the video stage says which stage to run instead
        with pytest.raises((ValueError, FileNotFoundError), match=message):
            load_pretrained_vae(path, v1.vae.model)


def test_w90_preset_is_quickstart_with_the_paper_window_and_a_curriculum() -> None:
    with initialize_config_dir(str(CONF), version_base="1.3"):
        w90 = compose("config", overrides=["experiment=vae_w90"])
        quick = compose("config", overrides=["experiment=quickstart"])
    assert w90.vae.model.window == w90.model.seqlen == w90.eval.window == 90
    assert w90.vae.train.max_steps == w90.vae.schedule.total == 3000
    for group in ("model", "loss", "optim"):  # every size and lever of the quickstart VAE
        expected = {**quick.vae[group], **({"window": 90} if group == "model" else {})}
        assert dict(w90.vae[group]) == expected, group
    from meva.training.vae_module import VAELitModule

    vae = OmegaConf.to_container(w90.vae, resolve=True)
    curriculum = vae["train"]["window_curriculum"]
    module = VAELitModule(model=vae["model"], lr=vae["optim"]["lr"], schedule=vae["schedule"],
                          loss=vae["loss"], window_curriculum=curriculum)  # fmt: skip
    assert [module.current_window(s, 90) for s in (0, 1999, 2000, 2999)] == [30, 30, 90, 90]
    assert module.lr_factor(1999) == 1.0 and module.lr_factor(2000) == pytest.approx(0.33)
    assert module.lr_factor(2999) == pytest.approx(0.33 * (1 - 499 / 501))


def test_mocap_preset_is_quickstart_on_the_real_motion_corpus() -> None:
    """experiment=mocap changes the motion corpus and nothing else, so the report's real-motion
    tables (``motion=mocap`` on a size preset) are this preset's runs."""
    with initialize_config_dir(str(CONF), version_base="1.3"):
        mocap = compose("config", overrides=["experiment=mocap"])
        quick = compose("config", overrides=["experiment=quickstart", "motion=mocap"])
        synthetic = compose("config", overrides=["experiment=quickstart"])
    assert OmegaConf.to_container(mocap) == OmegaConf.to_container(quick)
    assert mocap.motion.name == "mix" and set(mocap.motion.corpora) == {"bandai", "cmu"}
    assert mocap.motion.corpora.cmu.corpus.split.test == [2, 7, 16]
    assert mocap.vae == synthetic.vae and mocap.model == synthetic.model


def test_cotraining_mixes_the_second_corpus_in_at_its_share(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    own = [_clip(40, i) for i in range(2)]
    other = [_clip(60, 20 + i) for i in range(3)]
    seen = []

    def fake_load(motion, split, cache, label=None):
        seen.append((motion["name"], split, label))
        return other

    monkeypatch.setattr(vae_stage, "load_corpus", fake_load)
    cfg = _cfg(tmp_path, "+cotrain=synthetic", "vae.cotrain.share=0.25", "augment=none")
    augment = vae_stage.AugmentConfig.from_cfg(cfg.augment)
    parts = [CorpusPart("own", 1.0, own)]
    clips, weights = vae_stage._training_parts(cfg, parts, augment, window=12)
    assert seen == [("synthetic", "train", "synthetic")]
    assert clips[:2] == own and len(clips) == 5
    # The weights of the former _add_cotraining: (1 - share) / own windows, share / theirs.
    assert weights == [0.75 / 6] * 2 + [0.25 / 15] * 3
    windows = vae_stage.MotionWindows(clips, window=12, epoch_size=4000, clip_weights=weights)
    from_other = np.mean([windows[i]["clip"] >= 2 for i in range(4000)])
    assert abs(from_other - 0.25) < 0.03  # 9 of 15 whole windows are the other's: 0.6 unweighted
    none_cfg = _cfg(tmp_path, "augment=none")
    assert vae_stage._training_parts(none_cfg, parts, augment, window=12) == (own, None)
    with pytest.raises(ValueError, match=r"vae.cotrain.share: expected a fraction in \(0, 1\)"):
        vae_stage._training_parts(_cfg(tmp_path, "+cotrain=synthetic", "vae.cotrain.share=1.0"),
                                  parts, augment, window=12)  # fmt: skip


def test_mixed_corpora_and_cotraining_share_the_training_windows(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Two corpora of a mix at 0.8 / 0.2, plus co-training at 0.5: 0.4 / 0.1 / 0.5."""
    big, small = [_clip(60, i) for i in range(4)], [_clip(24, 10 + i) for i in range(2)]
    other = [_clip(36, 20)]
    monkeypatch.setattr(vae_stage, "load_corpus", lambda *a, **k: other)
    cfg = _cfg(tmp_path, "+cotrain=synthetic", "vae.cotrain.share=0.5", "augment=none")
    augment = vae_stage.AugmentConfig.from_cfg(cfg.augment)
    parts = [CorpusPart("big", 0.8, big), CorpusPart("small", 0.2, small)]
    clips, weights = vae_stage._training_parts(cfg, parts, augment, window=12)
    assert len(clips) == 7
    windows = vae_stage.MotionWindows(clips, window=12, epoch_size=6000, clip_weights=weights)
    drawn = np.array([windows[i]["clip"] for i in range(6000)])
    shares = [np.mean(drawn < 4), np.mean((drawn >= 4) & (drawn < 6)), np.mean(drawn == 6)]
    np.testing.assert_allclose(shares, [0.4, 0.1, 0.5], atol=0.03)  # unweighted: 0.74/0.15/0.11
