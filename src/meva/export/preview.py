"""An animated preview of a prediction and a still montage (matplotlib, headless).

Three panels per frame: the input keypoints (common-14, image pixels; the model's own 2D
projection in crop coordinates when the input has none), and the predicted SMPL-24 skeleton from
the front (the camera's view, x right, y up) and from the side (the camera's x axis pointing
away: depth z to the right, y up), root-centred, metres. The animation is an MP4 when ``ffmpeg``
is on the PATH and a GIF otherwise (Pillow, which matplotlib ships with); at most
``max_frames`` frames are drawn (evenly subsampled) so long sequences stay small.
"""

from __future__ import annotations

import logging
import os
import shutil
from pathlib import Path

import numpy as np

from meva.geometry.joints import SMPL_PARENTS

__all__ = ["COMMON14_EDGES", "write_montage", "write_preview"]

log = logging.getLogger(__name__)

# Common-14 bones (LSP order): legs, arms, shoulders to neck, hips, neck to head top.
COMMON14_EDGES: tuple[tuple[int, int], ...] = (
    (0, 1),
    (1, 2),
    (3, 4),
    (4, 5),
    (6, 7),
    (7, 8),
    (9, 10),
    (10, 11),
    (8, 12),
    (9, 12),
    (2, 3),
    (12, 13),
    (2, 8),
    (3, 9),
)
_SMPL_EDGES = tuple((j, p) for j, p in enumerate(SMPL_PARENTS) if p >= 0)
_FLIP_Y = np.array([1.0, -1.0, 1.0])  # camera frame (y down) → plots (y up)


def _views(joints: np.ndarray) -> tuple[np.ndarray, np.ndarray, float]:
    """Root-centred front (x, y) and side (z, y) coordinates (T, 24, 2) and a common half-range."""
    centred = (joints - joints[:, :1]) * _FLIP_Y
    front, side = centred[..., [0, 1]], centred[..., [2, 1]]
    half = float(np.abs(centred).max()) * 1.1 or 1.0
    return front, side, half


def _draw_2d(ax, points: np.ndarray, edges, colour: str, conf: np.ndarray | None = None) -> list:
    artists = []
    for a, b in edges:
        visible = conf is None or (conf[a] > 0 and conf[b] > 0)
        (line,) = ax.plot(
            points[[a, b], 0],
            points[[a, b], 1],
            "-",
            color=colour,
            lw=2,
            alpha=1.0 if visible else 0.0,
        )
        artists.append(line)
    return artists


def _setup(fig, keypoints: np.ndarray | None, crop: bool, half: float):
    axes = fig.subplots(1, 3)
    titles = ("input keypoints" if not crop else "predicted 2D (crop)", "front", "side")
    for ax, title in zip(axes, titles, strict=True):
        ax.set_title(title, fontsize=9)
        ax.set_aspect("equal")
        ax.set_xticks([])
        ax.set_yticks([])
    if keypoints is not None and not crop:
        xy = keypoints[..., :2][keypoints[..., 2] > 0]
        lo, hi = xy.min(axis=0), xy.max(axis=0)
        pad = 0.1 * float((hi - lo).max())
        axes[0].set_xlim(lo[0] - pad, hi[0] + pad)
        axes[0].set_ylim(hi[1] + pad, lo[1] - pad)  # image rows grow downwards
    else:
        axes[0].set_xlim(-1, 1)
        axes[0].set_ylim(1, -1)
    for ax in axes[1:]:
        ax.set_xlim(-half, half)
        ax.set_ylim(-half, half)
    return axes


def _panel_input(keypoints: np.ndarray | None, kp2d: np.ndarray) -> tuple[np.ndarray, bool]:
    """The left panel's points (T, 14, 3): the input keypoints, else the predicted projection."""
    if keypoints is not None:
        return keypoints, False
    conf = np.ones((*kp2d.shape[:2], 1))
    return np.concatenate([kp2d, conf], axis=-1), True


def _frames(num: int, max_frames: int) -> np.ndarray:
    return np.unique(np.linspace(0, num - 1, min(num, max_frames)).round().astype(int))


def write_preview(
    path_stem: Path,
    joints3d: np.ndarray,
    kp2d: np.ndarray,
    keypoints: np.ndarray | None,
    fps: float,
    max_frames: int = 300,
) -> Path:
    """Animate ``joints3d`` (T, 24, 3) camera-frame metres beside ``keypoints`` (T, 14, 3) pixels
    + confidence (or the predicted ``kp2d`` (T, 14, 2) crop coordinates when None); writes
    ``<path_stem>.mp4`` or ``.gif`` and returns its path."""
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib import animation
    from matplotlib import pyplot as plt

    points, crop = _panel_input(keypoints, kp2d)
    front, side, half = _views(joints3d)
    frames = _frames(len(joints3d), max_frames)
    step = len(joints3d) / len(frames)
    fig = plt.figure(figsize=(9, 3.2), dpi=80)
    axes = _setup(fig, points, crop, half)
    left = _draw_2d(axes[0], points[0], COMMON14_EDGES, "tab:orange", points[0, :, 2])
    mid = _draw_2d(axes[1], front[0], _SMPL_EDGES, "tab:blue")
    right = _draw_2d(axes[2], side[0], _SMPL_EDGES, "tab:blue")
    label = fig.suptitle("", fontsize=9)

    def update(k: int) -> list:
        t = frames[k]
        for lines, pts, edges in (
            (left, points[t], COMMON14_EDGES),
            (mid, front[t], _SMPL_EDGES),
            (right, side[t], _SMPL_EDGES),
        ):
            for line, (a, b) in zip(lines, edges, strict=True):
                line.set_data(pts[[a, b], 0], pts[[a, b], 1])
                if pts.shape[-1] == 3:
                    line.set_alpha(1.0 if pts[a, 2] > 0 and pts[b, 2] > 0 else 0.0)
        label.set_text(f"frame {t} / {len(joints3d)}")
        return [*left, *mid, *right, label]

    anim = animation.FuncAnimation(fig, update, frames=len(frames), blit=False)
    rate = max(fps / step, 1.0)
    if shutil.which("ffmpeg"):
        target, writer = path_stem.with_suffix(".mp4"), animation.FFMpegWriter(fps=rate)
    else:
        target, writer = path_stem.with_suffix(".gif"), animation.PillowWriter(fps=rate)
        log.info("ffmpeg is not on the PATH: the preview is a GIF (%s)", target.name)
    temp = target.with_name(f".{target.stem}.partial{target.suffix}")
    anim.save(str(temp), writer=writer)
    plt.close(fig)
    os.replace(temp, target)
    return target


def write_montage(
    path: Path,
    joints3d: np.ndarray,
    kp2d: np.ndarray,
    keypoints: np.ndarray | None,
    count: int = 6,
) -> Path:
    """A still PNG: ``count`` evenly spaced frames as columns, rows = input keypoints, front view,
    side view (the same panels as :func:`write_preview`)."""
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib import pyplot as plt

    points, crop = _panel_input(keypoints, kp2d)
    front, side, half = _views(joints3d)
    frames = _frames(len(joints3d), count)
    fig, axes = plt.subplots(
        3, len(frames), figsize=(1.8 * len(frames), 5.6), dpi=100, squeeze=False
    )
    seen = points[..., :2][points[..., 2] > 0]
    lo, hi = seen.min(axis=0), seen.max(axis=0)
    pad = 0.1 * float((hi - lo).max())
    for c, t in enumerate(frames):
        _draw_2d(axes[0, c], points[t], COMMON14_EDGES, "tab:orange", points[t, :, 2])
        axes[0, c].set_xlim(lo[0] - pad, hi[0] + pad)
        axes[0, c].set_ylim(hi[1] + pad, lo[1] - pad)
        axes[0, c].set_title(f"frame {t}", fontsize=8)
        _draw_2d(axes[1, c], front[t], _SMPL_EDGES, "tab:blue")
        _draw_2d(axes[2, c], side[t], _SMPL_EDGES, "tab:blue")
        for r in (1, 2):
            axes[r, c].set_xlim(-half, half)
            axes[r, c].set_ylim(-half, half)
        for r in range(3):
            axes[r, c].set_aspect("equal")
            axes[r, c].set_xticks([])
            axes[r, c].set_yticks([])
    rows = ("predicted 2D (crop)" if crop else "input keypoints", "front", "side")
    for r, name in enumerate(rows):
        axes[r, 0].set_ylabel(name, fontsize=8)
    fig.tight_layout()
    temp = path.with_name(f".{path.stem}.partial{path.suffix}")
    fig.savefig(temp, format="png")
    plt.close(fig)
    os.replace(temp, path)
    return path
