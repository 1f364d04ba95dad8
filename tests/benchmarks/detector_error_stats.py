"""The measures behind :data:`meva.video.detector_errors.REAL_DETECTOR`, taken on the Pose2Sim clip.

    python tests/benchmarks/detector_error_stats.py

Needs the extra (``pip install -e '.[video]'``) and ``../shared/data``. Reads ``cam03_json/``
(OpenPose BODY_25B) and runs the MediaPipe detector on ``cam03.mp4`` (the same 100 frames), then
logs, beside the constants the model holds: each track's jitter, dropouts and swaps
(:func:`~meva.video.detector_errors.measure_track`), OpenPose's confidence quantiles, and the two
tracks' disagreement (:func:`~meva.video.detector_errors.measure_disagreement`): per-joint
spread, bias, correlation time. Box sides are OpenPose's (1.2 × its keypoints' extent).
"""

from __future__ import annotations

import logging
from pathlib import Path

import numpy as np

from meva.geometry.joints import COMMON14_NAMES
from meva.video import detector_errors as model
from meva.video.openpose import read_openpose_folder
from meva.video.video_detector import read_video_track

CLIP = Path(__file__).resolve().parents[2] / ".." / "shared" / "data" / "video"
CLIP = CLIP / "pose2sim_single_person"
log = logging.getLogger("detector_error_stats")


def main() -> None:
    logging.basicConfig(level=logging.INFO, format="%(message)s")
    openpose = read_openpose_folder(CLIP / "cam03_json")
    mediapipe, found = read_video_track(CLIP / "cam03.mp4")
    frames = min(len(openpose.frame_ids), len(mediapipe.frame_ids))
    side = openpose.bboxes[:frames, 2]
    op, mp = openpose.keypoints[:frames], mediapipe.keypoints[:frames]
    log.info("%d frames at %s fps; OpenPose box side median %.0f px", frames, found.fps,
             float(np.median(side)))  # fmt: skip
    tracks = {"OpenPose": model.measure_track(op, side),
              "MediaPipe": model.measure_track(mp, side)}  # fmt: skip
    log.info("OpenPose jitter %.5f (model %.5f); MediaPipe jitter %.5f",
             tracks["OpenPose"]["white"], model.CLIP_WHITE,
             tracks["MediaPipe"]["white"])  # fmt: skip
    log.info("dropout fraction: OpenPose %.4f, MediaPipe %.4f (model %.4f), MediaPipe runs %s "
             "frames (mean %.3f s; model %.3f s)", tracks["OpenPose"]["dropout_fraction"],
             tracks["MediaPipe"]["dropout_fraction"], model.CLIP_DROPOUT_FRACTION,
             tracks["MediaPipe"]["dropout_runs"],
             np.mean(tracks["MediaPipe"]["dropout_runs"] or [0]) / found.fps,
             model.CLIP_DROPOUT_SECONDS)  # fmt: skip
    looked = sum(t["swap_pair_frames"] for t in tracks.values())
    log.info("swaps: OpenPose %d of %d, MediaPipe %d of %d pair-frames (model: %d looked at)",
             tracks["OpenPose"]["swaps"], tracks["OpenPose"]["swap_pair_frames"],
             tracks["MediaPipe"]["swaps"], tracks["MediaPipe"]["swap_pair_frames"],
             model.CLIP_SWAP_PAIR_FRAMES)  # fmt: skip
    if looked != model.CLIP_SWAP_PAIR_FRAMES:
        log.warning("pair-frames %d differ from the model's %d", looked,
                    model.CLIP_SWAP_PAIR_FRAMES)  # fmt: skip
    quantiles = tracks["OpenPose"]["confidence_quantiles"]
    gap = np.abs(quantiles - np.asarray(model.CLIP_CONFIDENCE_QUANTILES)).max()
    log.info("OpenPose confidence quantiles: largest difference from the model's %.4f", gap)
    dis = model.measure_disagreement(mp, op, side, found.fps)
    spread = dis["spread"]
    median = float(np.nanmedian(spread[:13]))
    log.info("disagreement: median distance %.4f; spread median (13 joints) %.5f (model %.5f); "
             "head top ratio %.2f (model %.2f); bias %.5f (model %.5f); correlation %.4f s "
             "(model %.4f s)", dis["median_distance"], median, model.CLIP_SPREAD_MEDIAN,
             spread[13] / median, model.CLIP_HEADTOP_RATIO, dis["bias"], model.CLIP_BIAS,
             dis["correlation_seconds"], model.CLIP_CORRELATION_SECONDS)  # fmt: skip
    coco = model.coco_spread_profile()
    log.info("| joint | clip spread | COCO sigma | model spread |")
    log.info("|---|---|---|---|")
    for j, name in enumerate(COMMON14_NAMES):
        log.info("| %s | %.5f | %s | %.5f |", name, spread[j],
                 "—" if np.isnan(coco[j]) else f"{coco[j]:.3f}",
                 model.REAL_DETECTOR.spread[j])  # fmt: skip


if __name__ == "__main__":
    main()
