"""``stage=predict``: run a trained video model on a user's sequence and export what it predicts.

:func:`predict_person` runs one :class:`~meva.video.predict_input.PredictInput` through the model
exactly as the ``eval`` stage does (:func:`meva.training.video_module.predict_sequence`: the
protocol's windows and seams, all windows batched, sequences shorter than the window padded and
cropped, the protocol's rotation post-filter), at the model's frame rate; an input at another
rate is resampled to it and the stitched outputs are sampled back at the input's frames
(linear on 6D pose, shape and camera, re-orthonormalised), so every output has one row per input
frame. :func:`run_predict_stage` writes, per person (``<name>`` from the input):

- ``<name>.npz`` (:data:`meva.export.prediction.NPZ_KEYS`, docs/predict.md);
- ``<name>.bvh`` (:mod:`meva.export.bvh_export`), with ``predict.bvh``;
- ``<name>_preview.gif`` / ``.mp4`` and ``<name>_montage.png`` (:mod:`meva.export.preview`), with
  ``predict.preview``;
- ``vibe_output.pkl`` for all people, with ``predict.vibe_pickle``;

and returns the summary that becomes the artifact's ``metrics.json``.
"""

from __future__ import annotations

import dataclasses
import logging
import time
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
import torch
from omegaconf import DictConfig

from meva.evaluation.protocol import Protocol
from meva.export.bvh_export import write_smpl_bvh
from meva.export.plausibility import plausibility
from meva.export.prediction import (
    camera_frame_translation,
    orig_camera,
    vibe_output,
    write_npz,
    write_vibe_pickle,
)
from meva.export.preview import write_montage, write_preview
from meva.models.projection import project_to_crop
from meva.plain_config import plain
from meva.precision import run_precision
from meva.training.eval_stage import load_checked_model
from meva.training.video_module import predict_sequence, sequence_outputs
from meva.video.keypoint_features import keypoint_vector
from meva.video.predict_input import PredictInput, read_predict_input, resample, sample_frames

__all__ = [
    "image_points",
    "model_fps",
    "plausibility_of",
    "predict_person",
    "prediction_protocol",
    "run_predict_stage",
]

log = logging.getLogger(__name__)

_STITCHED = ("pose_6d", "shape", "cam")


def prediction_protocol(cfg: DictConfig) -> Protocol:
    """The windows a prediction runs over: the model's W with ``predict.overlap`` frames of
    overlap, cut mid-overlap (the original code's windows, 10 by default: an evaluation's shared
    stride of 8 would cost a 90-frame model 10× the windows and buys a prediction nothing), or
    the evaluation protocol's own (``eval=``) with ``predict.overlap=null``. The rotation
    post-filter and every other key always come from ``eval``."""
    windows = cfg.predict.get("overlap", None)
    given = plain(cfg.eval)
    if windows is None:
        return Protocol.from_mapping(given)
    overlap = {"overlap": windows, "stride": None, "seam": "cut", "scheme": "explicit"}
    return Protocol.from_mapping({**given, **overlap})


def model_fps(cfg: DictConfig) -> float:
    """The frame rate the video model was trained at: ``video.fps`` (the simulated benchmark),
    else ``eval.fps``."""
    return float(cfg.video.get("fps", cfg.eval.fps))


def _model_features(meta: Mapping[str, Any], inp: PredictInput, kind: str) -> torch.Tensor:
    """The input as the model reads it (``kind``: ``video.features`` of the model's experiment,
    image features or keypoints); errors name what the model expects."""
    dim = int(meta["feature_dim"])
    if kind == "keypoints":
        keypoints = inp.crop_keypoints()
        if keypoints is None:
            raise ValueError(
                f"{inp.source}: this model reads 2D keypoints (+video.features=keypoints), but "
                "the input has no keypoints with boxes; give a folder of OpenPose JSON files "
                "or an npz with 'keypoints' and 'bboxes'"
            )
        return torch.from_numpy(keypoint_vector(keypoints))
    if inp.features is None:
        raise ValueError(
            f"{inp.source}: 2D keypoints only, but this model reads {dim}-d image features; "
            "use a model trained on keypoints (+video.features=keypoints, docs/predict.md)"
        )
    if inp.features.shape[1] != dim:
        raise ValueError(
            f"{inp.source}: features are {inp.features.shape[1]}-d, but the model expects "
            f"D={dim} (video.feature_dim of the experiment it was trained in)"
        )
    return torch.from_numpy(np.ascontiguousarray(inp.features, dtype=np.float32))


def predict_person(
    model: Any,
    meta: Mapping[str, Any],
    inp: PredictInput,
    protocol: Protocol,
    fps: float,
    chunk_size: int,
    kind: str = "backbone",
    precision: str = "fp32",
) -> dict[str, torch.Tensor]:
    """:func:`sequence_outputs` of one input at its own frames (see the module docstring), plus
    ``kp2d`` (T, 14, 2) the predicted joints projected into the crop."""
    at_rate, _ = resample(inp, fps)
    features = _model_features(meta, at_rate, kind)
    model.eval()
    with torch.no_grad():
        stitched = predict_sequence(
            model,
            features,
            protocol.window,
            protocol.overlap,
            protocol.seam,
            chunk_size,
            precision=precision,
        )
        if at_rate is not inp:  # back to the input's frames: model-rate position of each
            back = np.arange(inp.num_frames) * fps / inp.fps
            stitched = {
                k: torch.from_numpy(sample_frames(stitched[k].numpy(), back)) for k in _STITCHED
            }
        post = protocol.make_post_filter() if protocol.post_filter != "none" else None
        out = sequence_outputs(model.body, stitched, post)
        out["kp2d"] = project_to_crop(out["joints3d"], out["cam"])
    return out


def _arrays(
    inp: PredictInput,
    out: Mapping[str, torch.Tensor],
    model_key: str,
    model_name: str,
    focal_px: float | None,
) -> dict[str, Any]:
    cam = out["cam"].numpy().astype(np.float32)
    return {
        "pose": out["pose_aa"].reshape(-1, 72).numpy().astype(np.float32),
        "betas": out["shape"].numpy().astype(np.float32),
        "joints3d": out["joints3d_smpl24"].numpy().astype(np.float32),
        "joints3d_common14": out["joints3d"].numpy().astype(np.float32),
        "pred_cam": cam,
        "orig_cam": orig_camera(cam, inp.bboxes, inp.image_size),
        "transl": camera_frame_translation(cam, inp.bboxes, inp.image_size, focal_px),
        "bboxes": None if inp.bboxes is None else inp.bboxes.astype(np.float32),
        "keypoints": None if inp.keypoints is None else inp.keypoints.astype(np.float32),
        "filled": inp.filled.astype(bool),
        "frame_ids": inp.frame_ids.astype(np.int64),
        "fps": np.float64(inp.fps),
        "model_key": np.str_(model_key),
        "model": np.str_(model_name),
    }


def image_points(inp: PredictInput, kp2d: np.ndarray) -> np.ndarray | None:
    """The predicted joints ``kp2d`` (T, 14, 2, crop coordinates) in the input's pixels through
    its boxes; None when the input has no keypoints or boxes."""
    if inp.keypoints is None or inp.bboxes is None:
        return None
    side = np.maximum(inp.bboxes[:, 2], inp.bboxes[:, 3])
    return inp.bboxes[:, None, :2] + kp2d * side[:, None, None] / 2


def plausibility_of(inp: PredictInput, arrays: Mapping[str, Any], kp2d: np.ndarray,
                    fps: float) -> dict[str, float]:  # fmt: skip
    """:func:`meva.export.plausibility.plausibility` of one person's outputs (``arrays`` as
    written to its npz); the left/right agreement against the detections of the frames that were
    not filled in."""
    detected = None
    pixels = image_points(inp, kp2d)
    if pixels is not None:
        detected = inp.keypoints.astype(np.float64).copy()
        detected[inp.filled, :, 2] = 0.0
    return plausibility(arrays["joints3d"], arrays["joints3d_common14"], arrays["transl"], fps,
                        pixels, detected)  # fmt: skip


def reprojection_error(inp: PredictInput, kp2d: np.ndarray) -> dict[str, float]:
    """Median distance between the predicted common-14 joints projected into the image
    (``kp2d`` (T, 14, 2) crop coordinates through the boxes) and the input's detected keypoints
    (confidence > 0, frames not filled), in pixels and as a fraction of the box side; {} when
    the input has no keypoints."""
    pixels = image_points(inp, kp2d)
    if pixels is None:
        return {}
    side = np.maximum(inp.bboxes[:, 2], inp.bboxes[:, 3])
    seen = (inp.keypoints[..., 2] > 0) & ~inp.filled[:, None]
    dist = np.linalg.norm(pixels - inp.keypoints[..., :2], axis=-1)
    if not seen.any():
        return {}
    return {
        "reprojection_px_median": float(np.median(dist[seen])),
        "reprojection_box_median": float(np.median((dist / side[:, None])[seen])),
    }


def _bvh(
    path: Path, body: Any, out: Mapping[str, torch.Tensor], transl: np.ndarray, fps: float
) -> None:
    """The BVH of one person: the skeleton shaped by the sequence's mean betas."""
    betas = out["shape"].mean(dim=0)
    rest = body.rest_joints(betas).numpy()
    headtop = body.common14(torch.eye(3).expand(24, 3, 3), betas)[13].numpy()
    write_smpl_bvh(path, out["rotmat"].numpy(), rest, transl, fps, headtop)


def _prepared(inp: PredictInput, image_size: Any, fps: float) -> PredictInput:
    """``inp`` with ``predict.image_size`` where it has none; logs what the frame rate does."""
    if inp.image_size is None and image_size is not None:
        inp = dataclasses.replace(inp, image_size=(int(image_size[0]), int(image_size[1])))
    if not inp.fps_given:
        log.warning(
            "%s: no frame rate in the input; assuming the model's %g fps (set "
            "predict.fps=... if it differs)",
            inp.source,
            fps,
        )
    elif abs(inp.fps - fps) > 1e-6 * fps:
        log.info(
            "%s: %g fps, the model was trained at %g fps: resampling", inp.source, inp.fps, fps
        )
    return inp


def _export_person(
    out_dir: Path,
    p: DictConfig,
    body: Any,
    inp: PredictInput,
    out: Mapping[str, torch.Tensor],
    arrays: Mapping[str, Any],
) -> list[str]:
    """Write one person's ``.npz`` and, as ``predict.*`` asks, BVH, preview and montage; returns
    the file names."""
    files = [f"{inp.name}.npz"]
    write_npz(out_dir / files[0], arrays)
    if p.bvh:
        files.append(f"{inp.name}.bvh")
        _bvh(out_dir / files[-1], body, out, arrays["transl"], inp.fps)
    if p.preview:
        cam_joints = arrays["joints3d"] + arrays["transl"][:, None]
        kp2d, keypoints = out["kp2d"].numpy(), arrays["keypoints"]
        preview = write_preview(
            out_dir / f"{inp.name}_preview",
            cam_joints,
            kp2d,
            keypoints,
            inp.fps,
            int(p.preview_max_frames),
        )
        montage = write_montage(out_dir / f"{inp.name}_montage.png", cam_joints, kp2d, keypoints)
        files += [preview.name, montage.name]
    return files


def _shown(value: float | None, pattern: str) -> str:
    return "n/a" if value is None else pattern.format(value)


def _log_person(name: str, summary: Mapping[str, Any]) -> None:
    if "reprojection_px_median" in summary:
        log.info(
            "%s: median reprojection error of the common-14 joints against the input "
            "keypoints: %.1f px = %.3f of the box side",
            name,
            summary["reprojection_px_median"],
            summary["reprojection_box_median"],
        )
    p = summary.get("plausibility", {})
    if p:
        log.info(
            "%s without a 3D reference: bone length CV median %s (max %s), left/right exchanged "
            "against the 2D in %s of confident pairs, ground penetration in %s of frames, foot "
            "skate %s mm/frame in contact, acceleration %s mm/frame²",
            name, _shown(p["bone_cv_median"], "{:.3f}"), _shown(p["bone_cv_max"], "{:.3f}"),
            _shown(p.get("lr_swap_fraction"), "{:.1%}"),
            _shown(p["ground_penetration_fraction"], "{:.1%}"),
            _shown(p["foot_skate_mm_per_frame"], "{:.1f}"),
            _shown(p["accel_mm_per_frame2"], "{:.1f}"),
        )  # fmt: skip
    log.info(
        "%s: %d frames in %.2f s (%.0f frames/s) → %s",
        name,
        summary["frames"],
        summary["seconds"],
        summary["frames"] / max(summary["seconds"], 1e-9),
        ", ".join(summary["files"]),
    )


def run_predict_stage(
    cfg: DictConfig, out_dir: str | Path, video_checkpoint: str | Path, video_key: str
) -> dict[str, Any]:
    """Predict on ``cfg.predict.input`` with ``video_checkpoint`` (a video artifact's
    ``model.pt``) and write the outputs into ``out_dir`` (module docstring)."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    p, started = cfg.predict, time.perf_counter()
    model, meta, _ = load_checked_model(cfg, video_checkpoint)
    protocol = prediction_protocol(cfg)
    fps, kind = model_fps(cfg), str(cfg.video.get("features", "backbone"))
    inputs = read_predict_input(
        p.input,
        fps=p.fps,
        keypoint_format=p.keypoint_format,
        max_gap=int(p.max_gap),
        bbox_scale=float(p.bbox_scale),
    )
    chunk = int(meta["model"]["training"]["eval_chunk_size"])
    people: dict[str, Any] = {}
    vibe: dict[int, Any] = {}
    for pid, inp in enumerate(inputs):
        inp = _prepared(inp, p.image_size, fps)
        t0 = time.perf_counter()
        out = predict_person(model, meta, inp, protocol, fps, chunk, kind, run_precision(cfg))
        seconds = time.perf_counter() - t0
        arrays = _arrays(inp, out, video_key, meta["model"]["name"], p.focal_length_px)
        files = _export_person(out_dir, p, model.body, inp, out, arrays)
        if p.vibe_pickle:
            verts = model.body(out["rotmat"], out["shape"]).vertices.numpy().astype(np.float32)
            vibe[pid] = vibe_output(arrays, verts)
        people[inp.name] = {
            "frames": inp.num_frames,
            "fps": inp.fps,
            "seconds": seconds,
            "filled_frames": int(inp.filled.sum()),
            "files": files,
            **reprojection_error(inp, out["kp2d"].numpy()),
            "plausibility": plausibility_of(inp, arrays, out["kp2d"].numpy(), inp.fps),
        }
        _log_person(inp.name, people[inp.name])
    if vibe:
        write_vibe_pickle(out_dir / "vibe_output.pkl", vibe)
    return {
        "model_key": video_key,
        "model": meta["model"]["name"],
        "model_fps": fps,
        "people": people,
        "protocol": protocol.card(),
        "seconds": time.perf_counter() - started,
    }
