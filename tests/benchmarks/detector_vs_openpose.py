"""The video detector's common-14 keypoints against OpenPose's on the Pose2Sim clip.

    python tests/benchmarks/detector_vs_openpose.py [--frames N]

Needs the extra (``pip install -e '.[video]'``) and ``../shared/data``. Runs
:func:`meva.video.video_detector.read_video_track` on ``cam03.mp4`` and reads ``cam03_json/``
(OpenPose BODY_25B, frame for frame the same images) with
:func:`meva.video.openpose.read_openpose_folder`; logs, per common-14 joint and over all of them,
the median distance in pixels and as a fraction of OpenPose's box side (1.2 × its keypoints'
extent), on the joints both detect with confidence (> 0) in frames neither filled.
"""

from __future__ import annotations

import argparse
import logging
import time
from pathlib import Path

import numpy as np

from meva.geometry.joints import COMMON14_NAMES
from meva.video.openpose import read_openpose_folder
from meva.video.video_detector import read_video_track

CLIP = Path(__file__).resolve().parents[2] / ".." / "shared" / "data" / "video"
CLIP = CLIP / "pose2sim_single_person"
log = logging.getLogger("detector_vs_openpose")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=None, help="only the first N frames")
    args = parser.parse_args()
    logging.basicConfig(level=logging.INFO, format="%(message)s")
    started = time.perf_counter()
    track, found = read_video_track(CLIP / "cam03.mp4", max_frames=args.frames)
    seconds = time.perf_counter() - started
    openpose = read_openpose_folder(CLIP / "cam03_json")
    frames = min(len(track.frame_ids), len(openpose.frame_ids))
    assert (track.frame_ids[:frames] == openpose.frame_ids[:frames]).all()
    ours, theirs = track.keypoints[:frames], openpose.keypoints[:frames]
    both = (ours[..., 2] > 0) & (theirs[..., 2] > 0)
    both &= ~(track.filled[:frames] | openpose.filled[:frames])[:, None]
    dist = np.linalg.norm(ours[..., :2] - theirs[..., :2], axis=-1)
    side = openpose.bboxes[:frames, 2]
    log.info(
        "%d frames in %.1f s (%.1f frames/s), %s fps, %d×%d; %d without a detection; "
        "OpenPose box side median %.0f px",
        len(found.present),
        seconds,
        len(found.present) / seconds,
        found.fps,
        *found.image_size,
        int((~found.present).sum()),
        float(np.median(side)),
    )
    log.info("| joint | pairs | median px | median / box side |")
    log.info("|---|---|---|---|")
    for k, name in enumerate(COMMON14_NAMES):
        m = both[:, k]
        if m.any():
            px = float(np.median(dist[m, k]))
            rel = float(np.median(dist[m, k] / side[m]))
            log.info("| %s | %d | %.1f | %.3f |", name, int(m.sum()), px, rel)
        else:
            log.info("| %s | 0 | — | — |", name)
    rel_all = (dist / side[:, None])[both]
    log.info(
        "| all | %d | %.1f | %.3f |", int(both.sum()), float(np.median(dist[both])),
        float(np.median(rel_all)),
    )  # fmt: skip
    low = (ours[..., 2] == 0) & (theirs[..., 2] > 0)
    if low.any():
        log.info(
            "the detector's %d joints under its visibility threshold (confidence 0): median "
            "%.1f px from OpenPose's",
            int(low.sum()),
            float(np.median(dist[low])),
        )


if __name__ == "__main__":
    main()
