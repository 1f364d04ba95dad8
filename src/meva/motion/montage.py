"""Draws one PNG montage per action family of the motion generator, to check it by eye.

Each montage shows evenly spaced frames of one generated clip as stick figures, from the side
(looking at the body's right side at the clip's start: forward +Z to the right) and from the
front (the body's left, +X, to the right), with the ground line, plus the root path seen from
above with the facing direction. Left limbs are blue, right limbs red.

Run: ``python -m meva.motion.montage --out reports/figures`` (writes ``motion_<family>.png``).
"""

from __future__ import annotations

import argparse
import logging
from collections.abc import Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from meva.geometry.joints import SMPL24_NAMES, SMPL_PARENTS
from meva.motion.synthetic import ACTION_FAMILIES, AnnotatedClip, generate_annotated_clip

log = logging.getLogger(__name__)

# Clip lengths for the montages (None: the action's natural length).
MONTAGE_SECONDS: dict[str, float | None] = {
    "walk": 3.0,
    "run": 2.0,
    "side_step": 3.0,
    "idle": 4.0,
    "wave": 3.5,
    "arm_circles": 4.0,
}
FRAMES_PER_MONTAGE = 9
_VIEW_WIDTH = 1.9  # metres shown around the pelvis in each panel


def _bone_colour(joint: int) -> str:
    name = SMPL24_NAMES[joint]
    return "tab:blue" if name.startswith("l_") else "tab:red" if name.startswith("r_") else "0.2"


def _draw_skeleton(ax: plt.Axes, joints: np.ndarray, horizontal: int, flip: bool) -> None:
    """Stick figure of ``joints`` (24, 3) projected on (axis ``horizontal``, y)."""
    sign = -1.0 if flip else 1.0
    for j in range(1, 24):
        p = SMPL_PARENTS[j]
        ax.plot(
            sign * joints[[p, j], horizontal],
            joints[[p, j], 1],
            color=_bone_colour(j),
            lw=2.0,
            solid_capstyle="round",
        )
    ax.plot(sign * joints[15, horizontal], joints[15, 1] + 0.06, "o", ms=7, mfc="none", color="0.2")


def _frame_indices(annotated: AnnotatedClip, count: int) -> np.ndarray:
    """Evenly spaced frames; if the body ever leaves the ground, its highest frame replaces
    the nearest one, so jumps and running strides show their flight."""
    n = annotated.clip.num_frames
    frames = np.linspace(0, n - 1, count).round().astype(int)
    airborne = ~annotated.contact.any(axis=1)
    if airborne.any():
        feet = annotated.joints[:, [7, 8, 10, 11], 1].min(axis=1)
        top = int(np.argmax(np.where(airborne, feet, -np.inf)))
        frames[np.argmin(np.abs(frames - top))] = top
    return np.unique(frames)


def draw_montage(annotated: AnnotatedClip, path: Path, title: str) -> None:
    """Write the montage of ``annotated`` to ``path`` (PNG)."""
    joints = annotated.joints
    frames = _frame_indices(annotated, FRAMES_PER_MONTAGE)
    fig = plt.figure(figsize=(2.0 * FRAMES_PER_MONTAGE + 3.2, 5.6), dpi=80)
    grid = fig.add_gridspec(
        2, FRAMES_PER_MONTAGE + 2, width_ratios=[1] * FRAMES_PER_MONTAGE + [0.1, 1.6]
    )
    top = max(2.0, float(joints[..., 1].max()) + 0.15)
    for row, (horizontal, flip, label) in enumerate(((2, False, "side"), (0, False, "front"))):
        for col, f in enumerate(frames):
            ax = fig.add_subplot(grid[row, col])
            centre = joints[f, 0, horizontal]
            ax.axhline(0.0, color="0.5", lw=1.0)
            _draw_skeleton(ax, joints[f], horizontal, flip)
            ax.set_xlim(centre - _VIEW_WIDTH / 2, centre + _VIEW_WIDTH / 2)
            ax.set_ylim(-0.05, top)
            ax.set_aspect("equal")
            ax.set_xticks([])
            ax.set_yticks([] if col else [0.0, 0.5, 1.0, 1.5])
            if row == 0:
                flight = "" if annotated.contact[f].any() else " (airborne)"
                ax.set_title(f"t={f / annotated.clip.fps:.2f}s{flight}", fontsize=9)
            if col == 0:
                ax.set_ylabel(f"{label} (m)")
    ax = fig.add_subplot(grid[:, -1])
    root = joints[:, 0]
    ax.plot(root[:, 0], root[:, 2], color="0.3", lw=1.0)
    facing = _facing(annotated.clip.poses[:, 0])
    for f in frames:
        ax.annotate(
            "",
            xy=(root[f, 0] + 0.25 * facing[f, 0], root[f, 2] + 0.25 * facing[f, 2]),
            xytext=(root[f, 0], root[f, 2]),
            arrowprops={"arrowstyle": "->", "color": "tab:green"},
        )
    centre = 0.5 * (root[:, [0, 2]].min(axis=0) + root[:, [0, 2]].max(axis=0))
    half = 0.5 * max(1.5, float(np.ptp(root[:, [0, 2]], axis=0).max()) + 0.6)
    ax.set_xlim(centre[0] - half, centre[0] + half)
    ax.set_ylim(centre[1] - half, centre[1] + half)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m, body's left at start)")
    ax.set_ylabel("z (m, forward at start)")
    ax.set_title("root path, facing", fontsize=9)
    fig.suptitle(title)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path)
    plt.close(fig)


def _facing(root_aa: np.ndarray) -> np.ndarray:
    """Facing direction (n, 3) of the root axis-angle (n, 3): the rotated +Z axis."""
    from scipy.spatial.transform import Rotation

    return Rotation.from_rotvec(root_aa).apply(np.array([0.0, 0.0, 1.0]))


def write_montages(out: Path, families: Sequence[str] | None = None, seed: int = 0) -> list[Path]:
    """Generate one clip per family (subject from ``seed``) and write its montage under ``out``."""
    paths = []
    for name in families or list(ACTION_FAMILIES):
        seconds = MONTAGE_SECONDS.get(name)
        annotated = generate_annotated_clip(
            [name], None if seconds is None else [seconds], seed=seed, name=f"montage-{name}"
        )
        path = out / f"motion_{name}.png"
        draw_montage(annotated, path, f"synthetic motion: {name} (subject seed {seed})")
        log.info("Wrote %s", path)
        paths.append(path)
    return paths


def main(argv: Sequence[str] | None = None) -> None:
    """Command line: ``python -m meva.motion.montage --out reports/figures``."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("reports/figures"))
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--families", nargs="*", default=None, choices=sorted(ACTION_FAMILIES))
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(message)s")
    write_montages(args.out, args.families, args.seed)


if __name__ == "__main__":
    main()
