"""The video and eval stages end to end on a tiny simulated benchmark: checkpoints, model
selection on the validation split only, exact resume, evaluation with post-filters, the eval
artifact's arrays (per-frame curves, coarse vs fine joints) and the report's figures drawn from
them, VIBE with its discriminator, and the clear errors (no VAE artifact, windows, feature
sizes)."""

from __future__ import annotations

import dataclasses
import json
import logging
from pathlib import Path

import numpy as np
import pytest
import torch
from hydra import compose, initialize_config_dir
from omegaconf import OmegaConf

from meva.evaluation.metrics import accel_error_per_frame
from meva.evaluation.motion import MotionTally, plan_segments
from meva.evaluation.protocol import EvalSequence, Protocol, evaluate
from meva.evaluation.windows import plan_windows
from meva.geometry.body import build_body_model
from meva.geometry.rotations import rot6d_to_rotmat
from meva.report import figures
from meva.report.compose import RowComposer, RunPlan
from meva.report.results import lookup
from meva.report.specs import load_figure_specs
from meva.store import RunStore, run_stage
from meva.training import eval_stage, video_stage
from meva.training.vae_module import VAELitModule
from meva.training.video_model import load_video_model
from meva.training.video_module import predict_sequence
from meva.video.sources import video_split

pytestmark = [
    pytest.mark.filterwarnings("ignore:Checkpoint directory .* exists and is not empty"),
    pytest.mark.filterwarnings("ignore:Experiment logs directory .* exists and is not empty"),
    pytest.mark.filterwarnings("ignore:The given NumPy array is not writable"),
    pytest.mark.filterwarnings("ignore:.*does not have many workers"),
]
ROOT = Path(__file__).resolve().parents[2]
CONF = ROOT / "conf"
EXPERIMENT = "ci"  # the tiny sizes (conf/experiment/ci.yaml)
# The VAE standardises its poses, like the quickstart one (the no_pretrained_vae test checks that
# the statistics come from the training data).
OVERRIDES = ["trainer=ci", "vae.model.normalize=true"]


@pytest.fixture(scope="module")
def root(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """One project root per module, so the tiny benchmark is filmed once."""
    return tmp_path_factory.mktemp("video_stage")


def _cfg(root: Path, *overrides: str):
    with initialize_config_dir(str(CONF), version_base="1.3"):
        return compose("config", overrides=[f"experiment={EXPERIMENT}", *OVERRIDES,
                                        f"paths.root_dir={root}", *overrides])  # fmt: skip


@pytest.fixture(scope="module")
def vae_checkpoint(root: Path) -> Path:
    """A VAE checkpoint in the vae stage's format (weights untrained: the mechanics matter)."""
    cfg = _cfg(root)
    torch.manual_seed(0)
    module = VAELitModule(model=OmegaConf.to_container(cfg.vae.model))
    path = root / "vae" / "best.ckpt"
    path.parent.mkdir(parents=True, exist_ok=True)
    torch.save({"state_dict": module.state_dict(), "hyper_parameters": dict(module.hparams)}, path)
    return path


@pytest.fixture(scope="module")
def trained(root: Path, vae_checkpoint: Path) -> tuple[Path, dict, list[str]]:
    """A tiny MEVA run; also records which splits the stage read (the test split must not be)."""
    out = root / "runs" / "meva"
    seen: list[str] = []
    real = video_stage.video_split

    def guarded(cfg, split):
        seen.append(split)
        return real(cfg, split)

    with pytest.MonkeyPatch.context() as patch:
        patch.setattr(video_stage, "video_split", guarded)
        metrics = video_stage.run_video_stage(_cfg(root), out, resume=False,
                                              vae_checkpoint=vae_checkpoint)  # fmt: skip
    return out, metrics, seen


def test_video_stage_trains_selects_on_validation_and_exports(vae_checkpoint, trained) -> None:
    out, metrics, seen = trained
    assert seen == ["train", "val"]  # model selection never sees the test split
    for name in ("checkpoints/best.ckpt", "checkpoints/last.ckpt", "model.pt", "metrics.json",
                 "logs/metrics.csv"):  # fmt: skip
        assert (out / name).is_file(), name
    assert any((out / "tb").iterdir())
    assert metrics["global_step"] == 2 * 3 and metrics["model"] == "meva"
    assert json.loads((out / "metrics.json").read_text())["val"] == metrics["val"]
    best = torch.load(out / "checkpoints" / "best.ckpt", map_location="cpu", weights_only=True)
    last = torch.load(out / "checkpoints" / "last.ckpt", map_location="cpu", weights_only=True)
    assert last["global_step"] == 6  # the latest state, whether or not it was the best
    states = [c for k, c in best["callbacks"].items() if k.startswith("ModelCheckpoint")]
    scores = [c["best_model_score"] for c in states if c.get("best_model_score") is not None]
    assert scores[0].item() == pytest.approx(metrics["val"]["pa_mpjpe"])
    assert metrics["selected"].startswith("checkpoints/best.ckpt")
    log = (out / "logs" / "metrics.csv").read_text()
    assert "val/pa_mpjpe" in log and "train/kp2d" in log and "train/loss" in log
    # The frozen VAE is exported unchanged: no gradient ever reached it.
    model_state = torch.load(out / "model.pt", map_location="cpu", weights_only=True)["state_dict"]
    vae_state = torch.load(vae_checkpoint, map_location="cpu", weights_only=True)["state_dict"]
    for key, value in vae_state.items():
        assert torch.equal(model_state[key], value), key


@pytest.fixture(scope="module")
def plain_eval(root: Path, trained) -> tuple[Path, dict]:
    """The tiny MEVA evaluated under the default protocol (a stride of 8, cut mid-overlap)."""
    out = root / "eval" / "plain"
    return out, eval_stage.run_eval_stage(_cfg(root), out, trained[0] / "model.pt")


def _npz(path: Path) -> dict[str, np.ndarray]:
    with np.load(path, allow_pickle=False) as data:
        return {k: data[k] for k in data.files}


def test_eval_stage_scores_every_test_set_with_the_protocol(root, trained, plain_eval) -> None:
    out, _, _ = trained
    plain = plain_eval[1]
    assert set(plain["test"]) == {"wild", "studio"}
    # Sweeps optimise the validation number of the evaluated model, never a test number.
    assert plain["optimized_metric"] == trained[1]["val"]["pa_mpjpe"]
    for metrics in plain["test"].values():
        for key in ("mpjpe", "pa_mpjpe", "accel_error", "pve", "mpjpe_occluded"):
            assert key in metrics and metrics[key] == metrics[key], key  # present, not NaN
    assert "post-filter=none" in plain["protocol"]
    assert "W=12 stride 8 (O=4) seam=cut" in plain["protocol"]
    # The share of acceleration terms across a seam, per test set (2 sequences of 40 frames).
    seams = Protocol(window=12, stride=8, overlap=None, seam="cut").seam_fraction([40, 40])
    assert 0 < seams < 1
    for counts in plain["counts"].values():
        assert counts["seam_fraction"] == pytest.approx(seams)
    filtered = eval_stage.run_eval_stage(_cfg(root, "+ablation=slerp_filter"),
                                          root / "eval" / "slerp", out / "model.pt")  # fmt: skip
    assert "post-filter=average" in filtered["protocol"]
    # The average filter smooths the rotations, so the predicted joints accelerate less.
    for name in ("wild", "studio"):
        assert filtered["test"][name]["accel"] < plain["test"][name]["accel"]
    # The coarse VME motion is post-filtered like the output: it accelerates less too.
    coarse = {k: _npz(root / "eval" / k / "coarse_fine.npz") for k in ("plain", "slerp")}
    vme = [k for k in coarse["plain"] if k.endswith("/vme_joints")]
    assert vme and sorted(vme) == sorted(k for k in coarse["slerp"] if k.endswith("/vme_joints"))

    def accel(joints: np.ndarray) -> float:
        return float(np.linalg.norm(np.diff(joints, 2, axis=0), axis=-1).mean())

    for key in vme:
        assert accel(coarse["slerp"][key]) < accel(coarse["plain"][key]), key
    table = (root / "eval" / "plain" / "metrics.md").read_text()
    assert "| wild |" in table and "PA-MPJPE" in table


def test_eval_stage_writes_the_arrays_the_figures_read(root, trained, plain_eval) -> None:
    out, summary = plain_eval
    cfg = _cfg(root)
    assert eval_stage.PER_FRAME_FILE == figures.PER_FRAME_FILE == "per_frame.npz"
    assert eval_stage.COARSE_FINE_FILE == figures.COARSE_FINE_FILE == "coarse_fine.npz"
    per_sequence = json.loads((out / "per_sequence.json").read_text())
    written = json.loads((out / "metrics.json").read_text())
    curves, joints = _npz(out / "per_frame.npz"), _npz(out / "coarse_fine.npz")
    # Every sequence's curves, under the names of per_sequence.json (<dataset>/<sequence>).
    names = {t: sorted(v["per_sequence"]) for t, v in per_sequence.items()}
    assert sorted(curves) == sorted(f"{t}/{n}/{c}" for t, ns in names.items() for n in ns
                                    for c in ("accel_error", "mpjpe"))  # fmt: skip
    assert sorted(joints) == sorted(f"{t}/{n}/{p}" for t, ns in names.items() for n in ns
                                    for p in ("gt_joints", "vme_joints", "mrr_joints"))  # fmt: skip
    protocol = Protocol.from_mapping(OmegaConf.to_container(cfg.eval, resolve=True))
    for test, sequences in names.items():
        assert [n.split("/")[0] for n in sequences] == [test] * 2  # the dataset is the test set
        frames = 0
        for name in sequences:
            gt, vme, mrr = (joints[f"{test}/{name}/{p}"] for p in ("gt_joints", "vme_joints",
                                                                   "mrr_joints"))  # fmt: skip
            T = gt.shape[0]
            frames += T
            assert gt.shape == vme.shape == mrr.shape == (T, 14, 3) and mrr.dtype == np.float32
            assert all(np.isfinite(a).all() for a in (gt, vme, mrr))
            extent = np.abs(gt - gt[:, 2:4].mean(axis=1, keepdims=True)).max()
            assert 0.3 < extent < 1.5  # pelvis-relative, in metres (not millimetres)
            assert np.abs(vme - mrr).max() > 1e-5  # MRR refines the coarse motion
            accel, mpjpe = curves[f"{test}/{name}/accel_error"], curves[f"{test}/{name}/mpjpe"]
            assert accel.shape == (T - 2,) and mpjpe.shape == (T,)
            assert np.isfinite(accel).all() and np.isfinite(mpjpe).all()  # every frame valid
            entry = per_sequence[test]["per_sequence"][name]
            assert accel.mean() == pytest.approx(entry["accel_error"], rel=1e-9)
            assert mpjpe.mean() == pytest.approx(entry["mpjpe"], rel=1e-9)
            # The figure's error from the joints is the scored curve (mm/frame²).
            assert accel_error_per_frame(mrr, gt) == pytest.approx(accel, rel=1e-9)
        counts = written["counts"][test]
        assert (counts["n_frames"], counts["n_sequences"]) == (frames, 2)
        assert 0 < counts["seam_fraction"] < 1
        assert f"{frames} frames, 2 sequences" in per_sequence[test]["card"]
        # mrr_joints are the joints the metrics were computed from.
        again = evaluate([EvalSequence(n, joints[f"{test}/{n}/mrr_joints"],
                                       joints[f"{test}/{n}/gt_joints"]) for n in sequences],
                         protocol)  # fmt: skip
        for metric in ("mpjpe", "pa_mpjpe", "accel_error"):
            assert again.metrics[metric] == pytest.approx(written["test"][test][metric],
                                                          rel=1e-9), metric  # fmt: skip
    assert written["test"] == summary["test"] and "per_frame" not in written


def test_vme_joints_are_the_decoded_coarse_motion_stitched_like_the_output(
    root, trained, plain_eval
) -> None:
    """The first window's kept frames (cut seams: local [0, W − O/2)) of vme_joints are the VME
    pose of that window, posed with the output's shape."""
    cfg = _cfg(root)
    body = build_body_model(**OmegaConf.to_container(cfg.body))
    model, _ = load_video_model(trained[0] / "model.pt", body)
    seq = video_split(cfg, "test")["wild"].sequences[0]
    features = torch.from_numpy(np.asarray(seq.features, dtype=np.float32))
    with torch.no_grad():
        direct = model(features[None, :12], with_smpl24=False)
        vme = body.common14(rot6d_to_rotmat(direct["vme_pose_6d"][0].reshape(-1, 24, 6)),
                            direct["shape"][0])  # fmt: skip
    saved = _npz(plain_eval[0] / "coarse_fine.npz")[f"wild/wild/{seq.name}/vme_joints"]
    np.testing.assert_allclose(saved[:7], vme[:7].numpy(), atol=1e-5)
    assert np.abs(vme[:7].numpy() - direct["joints3d"][0, :7].numpy()).max() > 1e-5


def test_within_window_motion_is_scored_on_the_protocols_windows(root, trained, plain_eval):
    """metrics.json's motion figures are those of coarse_fine.npz's joints segmented by the
    protocol's window plan; and a VME held static inside each window reproduces no motion (its
    error is the ground truth's motion, up to the per-frame shape MRR regresses)."""
    out, summary = plain_eval
    joints = _npz(out / "coarse_fine.npz")
    cfg = _cfg(root)
    protocol = Protocol.from_mapping(OmegaConf.to_container(cfg.eval, resolve=True))
    for test, metrics in summary["test"].items():
        tallies = {"vme": MotionTally(), "mrr": MotionTally()}
        for key in sorted(k for k in joints if k.startswith(f"{test}/") and "/gt_" in k):
            gt = joints[key]
            plan = plan_windows(len(gt), protocol.window, protocol.overlap, protocol.seam)
            for part, tally in tallies.items():
                tally.add(joints[key.replace("/gt_", f"/{part}_")], gt, plan_segments(plan))
        assert metrics["vme_motion_error"] == pytest.approx(tallies["vme"].motion_error, rel=1e-6)
        assert metrics["motion_error"] == pytest.approx(tallies["mrr"].motion_error, rel=1e-6)
        assert metrics["gt_motion"] == pytest.approx(tallies["mrr"].gt_motion, rel=1e-6)
        assert metrics["gt_motion"] > 1.0
    assert "VME motion err" in (out / "metrics.md").read_text()
    # The artifact says which training recipe ran (the paper's here).
    assert summary["recipe"] == "paper losses (no latent matching)"
    assert "Training recipe: paper losses" in (out / "metrics.md").read_text()
    latent = {"loss": {"w_latent": 10.0}}
    assert eval_stage.training_recipe(latent) == ("paper losses + latent matching "
                                                  "w_latent=10 (not in the paper)")  # fmt: skip
    every = {"motion_code": "vae_encoder", "latent_init": "vae_mu",
             "loss": {"w_latent": 10.0, "w_vme_motion": 1000.0, "w_coarse": 1.0}}  # fmt: skip
    assert eval_stage.training_recipe(every) == (
        "paper losses + motion code = VAE encoder of coarse poses, w_coarse=1 + latent init "
        "vae_mu + latent matching w_latent=10 + VME-motion loss w_vme_motion=1000 (not in the "
        "paper)")  # fmt: skip

    body = build_body_model(**OmegaConf.to_container(cfg.body))
    model, _ = load_video_model(trained[0] / "model.pt", body)
    decode = model.decode_motion
    model.decode_motion = lambda z, frames: decode(z, frames)[:, :1].expand(-1, frames, -1)
    static = eval_stage.evaluate_sequences(model, video_split(cfg, "test")["wild"].sequences,
                                           protocol)["metrics"]  # fmt: skip
    assert static["vme_motion_error"] == pytest.approx(static["gt_motion"], rel=1e-3)
    assert abs(static["vme_motion_reproduced"]) < 1e-3


def test_vme_only_writes_coarse_joints_equal_to_its_output(root, vae_checkpoint, caplog) -> None:
    cfg = _cfg(root, "+ablation=vme_only", "model.training.epochs=1")
    out = root / "runs" / "vme_only"
    video_stage.run_video_stage(cfg, out, resume=False, vae_checkpoint=vae_checkpoint)
    with caplog.at_level(logging.INFO, logger=eval_stage.__name__):
        eval_stage.run_eval_stage(cfg, root / "eval" / "vme_only", out / "model.pt")
    assert "vme_joints equal to mrr_joints" in caplog.text
    joints = _npz(root / "eval" / "vme_only" / "coarse_fine.npz")
    vme = sorted(k for k in joints if k.endswith("/vme_joints"))
    assert len(vme) == 4
    for key in vme:  # without MRR the output pose is the VME pose
        np.testing.assert_array_equal(joints[key], joints[key.replace("/vme_", "/mrr_")])
    metrics = json.loads((root / "eval" / "vme_only" / "metrics.json").read_text())["test"]
    for m in metrics.values():
        assert m["vme_motion_error"] == m["motion_error"] and m["gt_motion"] > 0


def test_report_draws_both_figures_from_real_eval_artifacts(root, trained, tmp_path) -> None:
    """Each figure row's eval artifact is made by the eval stage under the key the report looks
    up (the row composed over the tiny config), then the report draws from it."""
    composer = RowComposer(ROOT, EXPERIMENT, [*OVERRIDES, f"paths.root_dir={root}"])
    for spec in load_figure_specs(ROOT / "ablations" / "figures.yaml"):
        runs = []
        for row in spec.rows:
            plan = composer.plan("eval", row.id, list(row.overrides), spec.seed, "test")
            assert isinstance(plan, RunPlan), plan
            stage = plan.stage_plan

            def evaluate_row(artifact, resume, cfg=plan.cfg):
                return eval_stage.run_eval_stage(cfg, artifact.path, trained[0] / "model.pt")

            run_stage(RunStore(plan.runs_dir), stage.stage, stage.key, stage.config,
                      evaluate_row, upstream=stage.upstream)  # fmt: skip
            runs.append(lookup(plan))
        assert all(r.done for r in runs)
        outcome = figures.build_figure(spec, runs, tmp_path)
        assert outcome.available, outcome.reason
        assert outcome.path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
        assert outcome.keys == tuple(r.plan.key for r in runs)
    # The table's protocol card counts the frames from metrics.json.
    assert runs[0].test_cards["wild"].endswith("frames, 2 sequences")


@pytest.mark.slow
def test_resume_continues_exactly(root, vae_checkpoint) -> None:
    whole = root / "runs" / "whole"
    video_stage.run_video_stage(_cfg(root), whole, False, vae_checkpoint)
    parts = root / "runs" / "parts"
    video_stage.run_video_stage(_cfg(root, "model.training.epochs=1"), parts, False,
                                vae_checkpoint)  # fmt: skip
    resumed = video_stage.run_video_stage(_cfg(root), parts, True, vae_checkpoint)
    assert resumed["global_step"] == 6

    def weights(path: Path) -> dict[str, torch.Tensor]:
        return torch.load(path, map_location="cpu", weights_only=True)["state_dict"]

    a, b = weights(whole / "checkpoints/last.ckpt"), weights(parts / "checkpoints/last.ckpt")
    assert a.keys() == b.keys()
    for key in a:
        torch.testing.assert_close(a[key], b[key], rtol=0, atol=0, msg=key)


def test_vibe_trains_without_vae_and_with_its_discriminator(root, caplog) -> None:
    overrides = ("+ablation=vibe", "model.seqlen=8", "model.discriminator.enabled=true",
                 "model.discriminator.hidden_size=8", "model.discriminator.attention_size=8",
                 "model.training.epochs=1")  # fmt: skip
    cfg = _cfg(root, *overrides)
    out = root / "runs" / "vibe"
    metrics = video_stage.run_video_stage(cfg, out, resume=False, vae_checkpoint=None)
    # Manual optimisation: Lightning counts both optimisers' steps.
    assert metrics["model"] == "vibe" and metrics["global_step"] == 2 * 3
    log = (out / "logs" / "metrics.csv").read_text()
    assert "train/disc_real" in log and "train/adv_gen" in log
    body = build_body_model(**OmegaConf.to_container(cfg.body))
    model, meta = load_video_model(out / "model.pt", body)
    assert model.discriminator is not None and meta["vae"] is None
    # VIBE has no coarse motion: its evaluation writes per-frame curves, no coarse_fine.npz.
    evaluated = root / "eval" / "vibe"
    evaluated.mkdir(parents=True)
    (evaluated / "coarse_fine.npz").write_bytes(b"stale")
    with caplog.at_level(logging.INFO, logger=eval_stage.__name__):
        eval_stage.run_eval_stage(_cfg(root, *overrides, "eval.stride=null", "eval.overlap=4"),
                                   evaluated,
                                   out / "model.pt")  # fmt: skip
    assert "VIBE has no coarse VME motion: no coarse_fine.npz" in caplog.text
    assert not (evaluated / "coarse_fine.npz").exists()
    curves = _npz(evaluated / "per_frame.npz")
    assert len(curves) == 2 * 2 * 2 and all(k.endswith(("/accel_error", "/mpjpe")) for k in curves)
    with pytest.raises(ValueError, match=r"VIBE outputs no \['vme_pose_6d'\]"):
        predict_sequence(model, torch.zeros(10, 16), 8, 0, "none", 4, extra=("vme_pose_6d",))
    with pytest.raises(ValueError, match="only MEVA has a coarse VME motion, not VIBE"):
        eval_stage.evaluate_sequences(model, [], video_stage.validation_protocol(8), coarse=True)


def test_missing_vae_artifact_says_what_to_run(root, monkeypatch) -> None:
    monkeypatch.setattr(video_stage, "video_split", lambda *a: pytest.fail("read data first"))
    with pytest.raises(FileNotFoundError, match=r"run `python src/run.py stage=vae`"):
        video_stage.run_video_stage(_cfg(root), root / "runs" / "x", False, None)
    with pytest.raises(FileNotFoundError, match=r"does not exist.*stage=vae"):
        video_stage.run_video_stage(_cfg(root), root / "runs" / "x", False, root / "nope.ckpt")


def test_vae_of_another_architecture_or_window_is_refused(root, vae_checkpoint, monkeypatch):
    monkeypatch.setattr(video_stage, "video_split", lambda *a: pytest.fail("read data first"))
    with pytest.raises(ValueError, match="latent_dim"):
        video_stage.run_video_stage(_cfg(root, "vae.model.latent_dim=6"), root / "runs" / "y",
                                    False, vae_checkpoint)  # fmt: skip
    with pytest.raises(ValueError, match=r"window 12.*vae\.model\.window=10"):
        video_stage.run_video_stage(_cfg(root, "vae.model.window=10"), root / "runs" / "y",
                                    False, vae_checkpoint)  # fmt: skip


def test_eval_rejects_windows_and_features_the_model_cannot_run(root, trained) -> None:
    out, _, _ = trained
    with pytest.raises(ValueError, match=r"eval\.window=20 is longer than the model's VAE window"):
        eval_stage.run_eval_stage(_cfg(root, "eval.window=20"), root / "eval" / "w",
                                   out / "model.pt")  # fmt: skip
    with pytest.raises(ValueError, match="trained on 16-d features"):
        eval_stage.run_eval_stage(_cfg(root, "video.feature_dim=8"), root / "eval" / "d",
                                   out / "model.pt")  # fmt: skip
    with pytest.raises(FileNotFoundError, match="stage=video"):
        eval_stage.run_eval_stage(_cfg(root), root / "eval" / "m", root / "missing.pt")


def test_unknown_model_keys_fail_before_any_work(root, monkeypatch) -> None:
    monkeypatch.setattr(video_stage, "video_split", lambda *a: pytest.fail("read data first"))
    with pytest.raises(ValueError, match=r"model\.training: unknown key\(s\) \['lrr'\]"):
        video_stage.run_video_stage(_cfg(root, "+model.training.lrr=1"), root / "z", False, None)
    with pytest.raises(ValueError, match=r"model: unknown key\(s\) \['use_stee'\]"):
        video_stage.run_video_stage(_cfg(root, "+model.use_stee=false"), root / "z", False, None)
    with pytest.raises(TypeError, match="hidden_sise"):
        cfg = _cfg(root, "+ablation=no_pretrained_vae", "+model.encoder.hidden_sise=3")
        video_stage.run_video_stage(cfg, root / "z", False, None)


def test_no_pretrained_vae_needs_no_artifact_and_normalises_from_the_data(root) -> None:
    cfg = _cfg(root, "+ablation=no_pretrained_vae", "model.training.epochs=1")
    assert cfg.vae.model.normalize  # the VAE works on standardised poses (OVERRIDES)
    out = root / "runs" / "scratch"
    metrics = video_stage.run_video_stage(cfg, out, resume=False, vae_checkpoint=None)
    assert metrics["global_step"] == 3
    state = torch.load(out / "model.pt", map_location="cpu", weights_only=True)["state_dict"]
    std = state["vae.pose_std"]
    # Statistics of the training split's SMPL labels, not the identity defaults.
    assert not torch.allclose(std, torch.ones_like(std)) and bool((std > 0).all())


def test_complete_windows_score_the_whole_windows_only(root, trained) -> None:
    """seam=complete (eval=paper for VIBE): the N mod W tail frames and sequences shorter than W
    are not scored; the frames of whole windows are, as under non-overlapping windows."""
    out, _, _ = trained
    model, _ = load_video_model(out / "model.pt", build_body_model(source="builtin"))
    sequences = video_split(_cfg(root), "test")["wild"].sequences
    W = 12
    lengths = [s.num_frames for s in sequences]
    short = dataclasses.replace(sequences[0], name="short", **{
        k: getattr(sequences[0], k)[: W - 1] for k in ("features", "kp2d", "w_smpl", "w_3d",
        "valid", "joints3d", "joints3d_smpl24", "pose", "betas", "trans", "bbox", "occluded")
    })  # fmt: skip
    complete = Protocol(window=W, overlap=None, seam=None, scheme="vibe", use_valid_mask=False)
    result = eval_stage.evaluate_sequences(model, [*sequences, short], complete)
    assert result["n_frames"] == sum(n - n % W for n in lengths)
    assert result["n_sequences"] == len(sequences)  # the 11-frame one is not scored
    assert (
        "VIBE's own scheme: windows W=12 non-overlapping, complete windows only" in result["card"]
    )
    # The scored frames are those of the non-overlapping plan's whole windows.
    none = Protocol(window=W, overlap=0, seam="none", use_valid_mask=False)
    cropped = [dataclasses.replace(s, **{k: getattr(s, k)[: s.num_frames - s.num_frames % W]
               for k in ("features", "kp2d", "w_smpl", "w_3d", "valid", "joints3d",
                         "joints3d_smpl24", "pose", "betas", "trans", "bbox", "occluded")})
               for s in sequences]  # fmt: skip
    reference = eval_stage.evaluate_sequences(model, cropped, none)
    assert result["metrics"]["mpjpe"] == pytest.approx(reference["metrics"]["mpjpe"])


def test_the_recipe_line_names_the_projections_training_steps() -> None:
    projected = {"motion_code": "vae_encoder", "loss": {"w_coarse": 1.0},
                 "code_projection": {"steps": 20, "lr": 0.1}}  # fmt: skip
    assert eval_stage.training_recipe(projected) == (
        "paper losses + motion code = VAE encoder of coarse poses, w_coarse=1 + code projected "
        "onto the decoder's motion (20 steps, lr 0.1) (not in the paper)")  # fmt: skip
    projected["code_projection"]["train_steps"] = 2
    assert "(20 steps, 2 in training, lr 0.1)" in eval_stage.training_recipe(projected)
    projected["code_projection"]["validation_steps"] = 0
    assert "(20 steps, 2 in training, 0 in validation, lr 0.1)" in eval_stage.training_recipe(
        projected
    )
