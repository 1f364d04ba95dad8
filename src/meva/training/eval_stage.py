"""The ``eval`` stage: score a trained video model on every test set under ``cfg.eval``.

:func:`run_eval_stage` reads a video artifact's ``model.pt`` (rebuilt by
:func:`meva.training.video_model.load_video_model`, with the body it was trained with), the test
split of ``cfg.video`` (``splits.test``: ``wild`` and ``studio`` on the simulated benchmark), and
the protocol ``cfg.eval`` (windows, seams, post-filter, valid mask, joint set), and writes into
``out_dir``:

- ``metrics.json``: per test set MPJPE, PA-MPJPE, ACC-ERR, …, PVE where the test set has SMPL
  labels, MPJPE on frames with an occluded joint where the data marks occlusion, and the
  within-window motion (:mod:`meva.evaluation.motion`: the output's and MEVA's VME's motion
  error beside the ground truth's motion, ``gt_motion``); each test
  set's frame and sequence ``counts``; the protocol card; the model's validation metrics;
- ``metrics.md``: the same as a Markdown table with the protocol card;
- ``per_sequence.json``: per test set the per-sequence metrics and the card;
- ``per_frame.npz``: per sequence its ``accel_error`` and ``mpjpe`` curves;
- ``coarse_fine.npz`` (MEVA only): ground-truth, coarse VME and refined MRR joints per sequence.

The two ``.npz`` files are what the report's figures read (:mod:`meva.report.figures`, same file
names). The scorer, :func:`evaluate_sequences`, is also what the video stage validates its
selected checkpoint with.

Bad input fails before any scoring: a missing or foreign ``model.pt``, a body config other than
the training one, an evaluation window longer than MEVA's VAE window, or test features of
another size than the model was trained on.
"""

from __future__ import annotations

import dataclasses
import json
import logging
import time
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import torch
from omegaconf import DictConfig
from tqdm import tqdm

from meva.evaluation.filters import RotationFilter
from meva.evaluation.motion import MotionTally, plan_segments, reproduced_share
from meva.evaluation.protocol import EvalResult, EvalSequence, Protocol, evaluate
from meva.evaluation.windows import plan_windows
from meva.geometry.body import BodyModel, build_body_model
from meva.geometry.rotations import rot6d_to_rotmat
from meva.models.meva import MEVA
from meva.models.vibe import VIBE
from meva.plain_config import plain
from meva.precision import run_precision
from meva.store import atomic_write
from meva.training.video_model import load_video_model
from meva.training.video_module import predict_sequence, sequence_outputs
from meva.video.dataset import VideoSequence, owned_tensor
from meva.video.sources import video_split

__all__ = [
    "COARSE_FINE_FILE",
    "PER_FRAME_FILE",
    "evaluate_sequences",
    "format_eval_table",
    "load_checked_model",
    "model_recipe",
    "run_eval_stage",
    "training_recipe",
]

log = logging.getLogger(__name__)

PER_FRAME_FILE = "per_frame.npz"  # meva.report.figures reads both files (same names there)
COARSE_FINE_FILE = "coarse_fine.npz"
_PER_FRAME_CURVES = ("accel_error", "mpjpe")


def _write_text(path: Path, text: str) -> None:
    with atomic_write(path, "w") as stream:
        stream.write(text)


def _write_npz(path: Path, arrays: Mapping[str, np.ndarray]) -> None:
    """Write ``arrays`` as a compressed npz, atomically."""
    with atomic_write(path) as stream:
        np.savez_compressed(stream, **arrays)


# ----------------------------------------------------------------------------------------------
# Scoring a model on whole sequences


def _coarse_joints(
    body: BodyModel, stitched: Mapping[str, torch.Tensor], post: RotationFilter | None
) -> torch.Tensor:
    """MEVA's coarse VME motion of one sequence as common-14 joints (N, 14, 3), metres: the
    stitched ``vme_pose_6d`` posed with the final output's stitched shape (VME has no shape of
    its own) after the same rotation post-filter as the final output."""
    rotmat = rot6d_to_rotmat(stitched["vme_pose_6d"].reshape(-1, 24, 6))
    if post is not None:
        rotmat = post(rotmat)
    return body.common14(rotmat, stitched["shape"])


def _scored_gt(seq: VideoSequence, protocol: Protocol) -> np.ndarray:
    """Ground-truth common-14 joints (T, 14, 3) float32, NaN on frames the protocol excludes."""
    gt = np.array(seq.joints3d, dtype=np.float32)
    if protocol.use_valid_mask:
        gt[~np.asarray(seq.valid, dtype=bool)] = np.nan
    return gt


def _leading(seq: VideoSequence, frames: int) -> VideoSequence:
    """``seq`` cut to its first ``frames`` frames (the frames ``seam=complete`` predicts)."""
    if frames == seq.num_frames:
        return seq
    cut = {f.name: getattr(seq, f.name) for f in dataclasses.fields(seq)}
    for key, value in cut.items():
        if isinstance(value, np.ndarray) and value.ndim >= 1 and value.shape[0] == seq.num_frames:
            cut[key] = value[:frames]
    return dataclasses.replace(seq, **cut)


def _per_frame(curves: Mapping[str, np.ndarray], frames: int) -> dict[str, np.ndarray]:
    """The ``accel_error`` (T−2,) and ``mpjpe`` (T,) curves of one sequence; all-NaN when the
    protocol kept none of its frames (``evaluate`` gives such a sequence no curves)."""
    lengths = {"accel_error": max(frames - 2, 0), "mpjpe": frames}
    return {k: np.asarray(curves[k]) if k in curves else np.full(lengths[k], np.nan)
            for k in _PER_FRAME_CURVES}  # fmt: skip


def _motion_tallies(model: MEVA | VIBE) -> dict[str, MotionTally]:
    """The within-window motion tallies an evaluation keeps: the output's (``""``) and, for
    MEVA, the VME's (``"vme_"``)."""
    return {"": MotionTally(), **({"vme_": MotionTally()} if isinstance(model, MEVA) else {})}


def _add_motion(
    tallies: Mapping[str, MotionTally], seq: VideoSequence, protocol: Protocol,
    joints: Mapping[str, torch.Tensor],
) -> None:  # fmt: skip
    """Add one sequence's common-14 ``joints`` (by tally prefix) to the within-window motion,
    segmented by the protocol's window plan (:mod:`meva.evaluation.motion`)."""
    if seq.joints3d is None:
        return
    plan = plan_windows(seq.num_frames, protocol.window, protocol.overlap, protocol.seam)
    pelvis = protocol.pelvis if protocol.joint_set == "common14" else "hips_midpoint"
    valid = np.asarray(seq.valid, dtype=bool) if protocol.use_valid_mask else None
    for prefix, tally in tallies.items():
        tally.add(joints[prefix].numpy(), np.asarray(seq.joints3d), plan_segments(plan), valid,
                  pelvis)  # fmt: skip


def _motion_metrics(tallies: Mapping[str, MotionTally]) -> dict[str, float]:
    """``gt_motion``, ``motion_error``, ``motion_reproduced`` and (MEVA) ``vme_motion_error``,
    ``vme_motion_reproduced``; empty when no sequence had common-14 labels."""
    if not tallies[""].frames:
        return {}
    out = {"gt_motion": tallies[""].gt_motion}
    for prefix, tally in tallies.items():
        out[f"{prefix}motion_error"] = tally.motion_error
        out[f"{prefix}motion_reproduced"] = reproduced_share(tally.motion_error, tally.gt_motion)
    return out


def _predict_one(
    model: MEVA | VIBE,
    seq: VideoSequence,
    protocol: Protocol,
    post: RotationFilter | None,
    with_verts: bool,
    chunk_size: int,
    with_vme: bool,
    precision: str,
) -> tuple[dict[str, torch.Tensor], torch.Tensor | None, torch.Tensor | None]:
    """One sequence through the model under ``protocol``: (the stitched outputs, the VME's
    common-14 joints when ``with_vme``, the ground-truth vertices when ``with_verts``)."""
    body = model.body
    features = owned_tensor(seq.features, np.float32)
    with torch.no_grad():
        stitched = predict_sequence(model, features, protocol.window, protocol.overlap,
                                    protocol.seam, chunk_size,
                                    extra=("vme_pose_6d",) if with_vme else (),
                                    precision=precision)  # fmt: skip
        out = sequence_outputs(body, stitched, post, with_vertices=with_verts)
        vme = _coarse_joints(body, stitched, post) if with_vme else None
        gt_verts = None
        if with_verts:
            pose = owned_tensor(seq.pose, np.float32).reshape(-1, 24, 3)
            gt_verts = body(pose, owned_tensor(seq.betas, np.float32))
            gt_verts = gt_verts.vertices
    return out, vme, gt_verts


def _occluded_mpjpe(result: EvalResult, occluded: Mapping[str, np.ndarray]) -> dict[str, Any]:
    """MPJPE over the scored frames with an occluded joint (``mpjpe_occluded``, and their
    count); empty when the data marks no occlusion."""
    if not occluded:
        return {}
    errors = [result.per_frame[name]["mpjpe"][mask] for name, mask in occluded.items()]
    errors = np.concatenate(errors)
    errors = errors[~np.isnan(errors)]
    return {"mpjpe_occluded": float(errors.mean()) if errors.size else float("nan"),
            "n_occluded_frames": int(errors.size)}  # fmt: skip


def evaluate_sequences(
    model: MEVA | VIBE,
    sequences: Sequence[VideoSequence],
    protocol: Protocol,
    chunk_size: int = 32,
    progress: bool = False,
    coarse: bool = False,
    precision: str = "fp32",
) -> dict[str, Any]:
    """Run ``model`` (eval mode) over whole ``sequences`` under ``protocol`` (windows, seams,
    post-filter) and score them. Returns ``metrics`` (MPJPE, PA-MPJPE, ACC-ERR, …; ``pve`` when
    every sequence has SMPL labels; ``mpjpe_occluded`` when the data marks occlusion; the
    within-window motion of :mod:`meva.evaluation.motion` on common-14 joints, segmented by the
    protocol's windows: ``gt_motion``, ``motion_error`` and ``motion_reproduced`` of the output
    and, for MEVA, ``vme_motion_error`` and ``vme_motion_reproduced`` of the VME pose), the
    per-sequence values, ``n_frames`` (evaluated frames), ``n_sequences``, ``seam_fraction`` (of
    the kept acceleration terms, those across a window seam), the protocol ``card``
    and ``per_frame``: per sequence its ``accel_error`` (T−2,) and ``mpjpe`` (T,) curves of
    :func:`meva.evaluation.evaluate` (protocol units, NaN where a term or frame was excluded).

    Sequences are named ``<dataset>/<sequence>`` throughout. With ``coarse`` (MEVA only) the
    result also has ``coarse_fine``: per sequence with common-14 labels ``gt_joints``
    (NaN on excluded frames), ``vme_joints`` (:func:`_coarse_joints`: stitched like the output)
    and ``mrr_joints`` (the final output, the joints scored under ``joint_set=common14``), each
    (T, 14, 3) float32 in metres. ``precision`` (resolved, :mod:`meva.precision`) is the
    network's; the card ends with it; outputs, body model and metrics are fp32/fp64 either way."""
    if protocol.joint_set not in ("common14", "smpl24"):
        raise ValueError(
            f"eval.joint_set={protocol.joint_set!r}: the video models are scored on common14 or "
            "smpl24 (the simulated and VIBE-format test sets store those joints)"
        )
    if coarse and not isinstance(model, MEVA):
        raise ValueError(f"coarse=True: only MEVA has a coarse VME motion, not "
                         f"{type(model).__name__}")  # fmt: skip
    key = "joints3d" if protocol.joint_set == "common14" else "joints3d_smpl24"
    with_verts = all(s.pose is not None and s.betas is not None for s in sequences)
    post = protocol.make_post_filter() if protocol.post_filter != "none" else None
    model.eval()
    evaluated, occluded, coarse_fine, frames = [], {}, {}, {}
    tallies = _motion_tallies(model)
    for seq in tqdm(sequences, desc="evaluate", unit="seq", disable=None if progress else True):
        gt = getattr(seq, key)
        if gt is None:
            raise ValueError(f"sequence {seq.dataset}/{seq.name}: no {key} labels to score")
        name = f"{seq.dataset}/{seq.name}"
        scored = protocol.scored_frames(seq.num_frames)
        if scored == 0:  # seam=complete (VIBE's evaluator) drops sequences shorter than W
            log.info("evaluate: %s (%d frames) is shorter than one window; not scored <eval.seam"
                     "=complete>", name, seq.num_frames)  # fmt: skip
            continue
        seq = _leading(seq, scored)
        gt = getattr(seq, key)
        out, vme, gt_verts = _predict_one(model, seq, protocol, post, with_verts, chunk_size,
                                          "vme_" in tallies, precision)  # fmt: skip
        _add_motion(tallies, seq, protocol, {"": out["joints3d"], "vme_": vme})
        if coarse and seq.joints3d is not None:
            coarse_fine[name] = {"gt_joints": _scored_gt(seq, protocol),
                                 "vme_joints": vme.numpy(),
                                 "mrr_joints": out["joints3d"].numpy()}  # fmt: skip
        evaluated.append(EvalSequence(
            name=name, pred_joints=out[key], gt_joints=np.asarray(gt),
            pred_verts=out.get("vertices"), gt_verts=gt_verts, valid=np.asarray(seq.valid),
        ))  # fmt: skip
        frames[name] = seq.num_frames
        if seq.occluded is not None:
            occluded[name] = np.asarray(seq.occluded).any(axis=1)
    result = evaluate(evaluated, protocol)
    metrics = {**result.metrics, **_occluded_mpjpe(result, occluded), **_motion_metrics(tallies)}
    summary = {
        "metrics": metrics,
        "per_sequence": {k: dict(v) for k, v in result.per_sequence.items()},
        "per_frame": {k: _per_frame(result.per_frame[k], n) for k, n in frames.items()},
        "n_frames": result.n_frames,
        "n_sequences": result.n_sequences,
        "seam_fraction": result.seam_fraction,
        "card": f"{result.card} | precision={precision}",
        "pve": "computed" if with_verts else "not computed: some sequences have no SMPL labels",
    }
    if coarse:
        summary["coarse_fine"] = coarse_fine
    return summary


# ----------------------------------------------------------------------------------------------
# The eval stage


def _max_window(model: MEVA | VIBE) -> int | None:
    return model.vae.window if isinstance(model, MEVA) else None


def _write_eval_arrays(out_dir: Path, results: Mapping[str, Mapping[str, Any]]) -> None:
    """``per_frame.npz`` and, when the results have them, ``coarse_fine.npz`` (keys
    ``<test set>/<dataset>/<sequence>/<array>``); a stale ``coarse_fine.npz`` is removed."""
    _write_npz(out_dir / PER_FRAME_FILE, {
        f"{test}/{name}/{curve}": values for test, r in results.items()
        for name, curves in r["per_frame"].items() for curve, values in curves.items()
    })  # fmt: skip
    coarse = {f"{test}/{name}/{part}": joints for test, r in results.items()
              for name, parts in r.get("coarse_fine", {}).items()
              for part, joints in parts.items()}  # fmt: skip
    if coarse:
        _write_npz(out_dir / COARSE_FINE_FILE, coarse)
    else:
        (out_dir / COARSE_FINE_FILE).unlink(missing_ok=True)


def _coarse_for(model: MEVA | VIBE) -> bool:
    """Whether the eval stage writes ``coarse_fine.npz`` for ``model`` (MEVA only; logged)."""
    if not isinstance(model, MEVA):
        log.info("%s has no coarse VME motion: no %s", type(model).__name__, COARSE_FINE_FILE)
        return False
    if not model.use_mrr:
        log.info("MEVA without MRR <model.use_mrr=false>: the output pose is the VME pose, so "
                 "%s has vme_joints equal to mrr_joints", COARSE_FINE_FILE)  # fmt: skip
    return True


def model_recipe(meta: Mapping[str, Any]) -> str:
    """How the evaluated model was trained, in words: the authors' training for a released
    checkpoint (:mod:`meva.released.stage`), else :func:`training_recipe`."""
    released = meta.get("released")
    if released:
        return (f"released {released['kind']} checkpoint {released['file']} (the authors' "
                f"training; sha256 {released['sha256'][:12]})")  # fmt: skip
    return training_recipe(meta["model"])


def training_recipe(model_cfg: Mapping[str, Any]) -> str:
    """Which training recipe a video model's resolved ``model`` config ran, in words: the
    paper's losses, or with each switch of issue #20 that is on (none is in the paper): the motion
    code from the VAE encoder of coarse poses (and its projection onto the decoder's motion), the
    latent initialisation, latent matching and the VME-motion loss."""
    loss = model_cfg.get("loss", {})
    extras = []
    motion_code = model_cfg.get("motion_code", "e_motion")
    if motion_code != "e_motion":
        tuned = " (tuned)" if motion_code == "vae_encoder_tuned" else ""
        extras.append(f"motion code = VAE encoder{tuned} of coarse poses, "
                      f"w_coarse={float(loss.get('w_coarse', 0.0)):g}")  # fmt: skip
        projection = model_cfg.get("code_projection") or {}
        if int(projection.get("steps", 0)) > 0:
            trained = "".join(
                f", {int(projection[key])} in {phase}"
                for key, phase in (("train_steps", "training"), ("validation_steps", "validation"))
                if projection.get(key) is not None
            )
            extras.append(
                f"code projected onto the decoder's motion ({int(projection['steps'])} steps"
                f"{trained}, lr {float(projection.get('lr', 0.1)):g})"
            )
    if model_cfg.get("latent_init", "none") != "none":
        extras.append(f"latent init {model_cfg['latent_init']}")
    if float(loss.get("w_latent", 0.0)) > 0:
        extras.append(f"latent matching w_latent={float(loss['w_latent']):g}")
    if float(loss.get("w_vme_motion", 0.0)) > 0:
        extras.append(f"VME-motion loss w_vme_motion={float(loss['w_vme_motion']):g}")
    if not extras:
        return "paper losses (no latent matching)"
    return f"paper losses + {' + '.join(extras)} (not in the paper)"


def _log_motion(test: str, m: Mapping[str, float]) -> None:
    """Log a test set's within-window motion (MEVA: the VME's and MRR's)."""
    if "vme_motion_error" in m:
        log.info("test %s: within-window motion error VME %.1f, MRR %.1f mm of the ground "
                 "truth's motion %.1f mm (the VME reproduces %.0f %% of it)", test,
                 m["vme_motion_error"], m["motion_error"], m["gt_motion"],
                 100 * m["vme_motion_reproduced"])  # fmt: skip
    elif "motion_error" in m:
        log.info("test %s: within-window motion error %.1f mm of the ground truth's motion "
                 "%.1f mm", test, m["motion_error"], m["gt_motion"])  # fmt: skip


def load_checked_model(
    cfg: DictConfig, video_checkpoint: str | Path
) -> tuple[MEVA | VIBE, dict[str, Any], Protocol]:
    """The video model at ``video_checkpoint`` (with its saved metadata) and the protocol
    ``cfg.eval``, checked against each other: the config's body must be the training body, and
    the window no longer than MEVA's VAE window (the eval and predict stages both load so)."""
    body_cfg = plain(cfg.body)
    model, meta = load_video_model(video_checkpoint, build_body_model(**body_cfg))
    if meta["body"] != body_cfg:
        raise ValueError(
            f"video model {video_checkpoint} was trained with body {meta['body']}, but the "
            f"config has body {body_cfg}; use the training body"
        )
    protocol = Protocol.from_mapping(plain(cfg.eval))
    if protocol.window != model.seqlen:
        log.warning("eval.window=%d differs from the window the model was trained on "
                    "(model.seqlen=%d)", protocol.window, model.seqlen)  # fmt: skip
    limit = _max_window(model)
    if limit is not None and protocol.window > limit:
        raise ValueError(
            f"eval.window={protocol.window} is longer than the model's VAE window W={limit}; "
            f"evaluate with eval.window ≤ {limit} (the default follows model.seqlen)"
        )
    return model, meta, protocol


def run_eval_stage(
    cfg: DictConfig, out_dir: str | Path, video_checkpoint: str | Path
) -> dict[str, Any]:
    """Evaluate ``video_checkpoint`` (a video artifact's ``model.pt``) on every test dataset of
    ``cfg.video`` under the protocol ``cfg.eval``. Writes into ``out_dir``:

    - ``metrics.json`` (returned): ``test`` (per test set its metrics), ``counts`` (per test set
      ``n_frames``, the evaluated frames, ``n_sequences`` and ``seam_fraction``), ``protocol``
      (the card),
      ``val``, ``model``, ``recipe`` (:func:`model_recipe`), ``selected``,
      ``optimized_metric`` (the validation PA-MPJPE);
    - ``metrics.md`` (a table with the card) and ``per_sequence.json`` (per test set the
      per-sequence metrics and the card with the counts);
    - ``per_frame.npz``: for every test set and sequence ``<test set>/<dataset>/<sequence>/
      accel_error`` (T−2,) and ``.../mpjpe`` (T,), float64, the protocol's units, NaN where a
      term or frame was excluded (``EvalResult.per_frame``; the names are those of
      ``per_sequence.json``);
    - ``coarse_fine.npz``, MEVA only (VIBE has no coarse motion: not written, logged; for
      ``+ablation=vme_only`` it is written and ``vme_joints`` equal ``mrr_joints``):
      ``.../gt_joints``, ``.../vme_joints``, ``.../mrr_joints`` (T, 14, 3) float32 common-14
      joints in metres, for every sequence with common-14 labels (see
      :func:`evaluate_sequences`).
    """
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    model, meta, protocol = load_checked_model(cfg, video_checkpoint)
    test = video_split(cfg, "test")
    feature_dims = {s.feature_dim for part in test.values() for s in part.sequences}
    if feature_dims != {int(meta["feature_dim"])}:
        raise ValueError(
            f"the test features are {sorted(feature_dims)}-d but the model was trained on "
            f"{meta['feature_dim']}-d features; evaluate on the video data it was trained for"
        )
    chunk = int(meta["model"]["training"]["eval_chunk_size"])
    coarse = _coarse_for(model)
    results: dict[str, Any] = {}
    for name, part in test.items():
        if not part.sequences:
            raise ValueError(f"test set {name!r} has no sequences")
        started = time.perf_counter()
        results[name] = evaluate_sequences(model, part.sequences, protocol, chunk, progress=True,
                                           coarse=coarse, precision=run_precision(cfg))  # fmt: skip
        results[name]["seconds"] = time.perf_counter() - started
        m = results[name]["metrics"]
        log.info("test %s: MPJPE %.1f, PA-MPJPE %.1f, ACC-ERR %.2f (%s)", name, m["mpjpe"],
                 m["pa_mpjpe"], m["accel_error"], results[name]["card"])  # fmt: skip
        _log_motion(name, m)
    counts = {k: {"n_frames": int(v["n_frames"]), "n_sequences": int(v["n_sequences"]),
                  "seam_fraction": float(v["seam_fraction"])}
              for k, v in results.items()}  # fmt: skip
    card = f"{protocol.card()} | precision={run_precision(cfg)}"
    summary = {
        "model": meta["model"]["name"],
        "recipe": model_recipe(meta),
        "selected": meta["selected"],
        "protocol": card,
        "test": {k: v["metrics"] for k, v in results.items()},
        "counts": counts,
        "val": meta["val_metrics"],
        # A sweep optimises the validation PA-MPJPE of the evaluated model, never a test number
        # (a released checkpoint has none).
        "optimized_metric": meta["val_metrics"].get("pa_mpjpe"),
    }
    _write_eval_arrays(out_dir, results)
    _write_text(out_dir / "per_sequence.json", json.dumps(
        {k: {"per_sequence": v["per_sequence"], "card": v["card"], "pve": v["pve"]}
         for k, v in results.items()}, indent=1))  # fmt: skip
    _write_text(out_dir / "metrics.md", format_eval_table(summary["test"], card)
                + f"\nTraining recipe: {summary['recipe']}\n")  # fmt: skip
    _write_text(out_dir / "metrics.json", json.dumps(summary, indent=2))
    return summary


def format_eval_table(test: Mapping[str, Mapping[str, float]], card: str) -> str:
    """A Markdown table of the test metrics (one row per test set) with the protocol card; the
    within-window motion columns (mm) are the VME's and the output's motion error beside the
    ground truth's motion (:mod:`meva.evaluation.motion`)."""
    columns = [("mpjpe", "MPJPE"), ("pa_mpjpe", "PA-MPJPE"), ("accel_error", "ACC-ERR"),
               ("pve", "PVE"), ("mpjpe_occluded", "MPJPE (occluded)"),
               ("vme_motion_error", "VME motion err"), ("motion_error", "motion err"),
               ("gt_motion", "GT motion")]  # fmt: skip
    shown = [(k, t) for k, t in columns if any(k in m for m in test.values())]
    lines = ["| test set | " + " | ".join(t for _, t in shown) + " |",
             "|---|" + "---|" * len(shown)]  # fmt: skip
    for name, m in test.items():
        cells = [f"{m[k]:.1f}" if k in m else "—" for k, _ in shown]
        lines.append(f"| {name} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + f"\n\n{card}\n"
