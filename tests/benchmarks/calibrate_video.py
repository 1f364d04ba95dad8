"""Calibration of the simulated video benchmark: does a frame-wise model jitter, and by how much?

Trains a frame-wise baseline — an MLP from one frame's features to the SMPL pose (6D) and shape,
joints through the body model — on the 3D datasets of the ``train`` split for a fixed number of
steps (about 1–2 minutes on one CPU thread; deterministic for a seed), then evaluates it on the
``test`` split's flavours, raw and after a centred 5-frame moving average of its joints. The
benchmark is calibrated when, on ``wild``, the raw ACC-ERR is at least 3× the smoothed one
(per-frame evidence noise makes a frame-wise model jitter) while MPJPE stays in 40–150 mm (room
left for temporal models). MPJPE is also reported on the frames with an occluded limb and on the
others, since occlusion of one limb barely moves the headline number.

    python tests/benchmarks/calibrate_video.py [--steps 1500] [hydra overrides ...]
    python tests/benchmarks/calibrate_video.py video.feature_dim=2048   # the paper's D

Prints the figures (docs/video.md quotes them) and exits non-zero when a criterion fails.
Metrics: common-14 joints, pelvis (hip midpoint) aligned, mm; ACC-ERR in mm/frame², 30 fps.
"""

from __future__ import annotations

import argparse
import logging
import sys
import time
from pathlib import Path

import numpy as np
import torch
from hydra import compose, initialize_config_dir
from torch import nn

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "src"))

from meva.evaluation.metrics import (  # noqa: E402
    accel_error_per_frame,
    mpjpe_per_frame,
    pa_mpjpe_per_frame,
)
from meva.geometry.body import BodyModel  # noqa: E402
from meva.geometry.rotations import aa_to_rotmat, rot6d_to_rotmat  # noqa: E402
from meva.video.dataset import VideoSequence  # noqa: E402
from meva.video.sources import video_split  # noqa: E402

log = logging.getLogger("calibrate_video")

SMOOTH_FRAMES = 5
ACC_RATIO_MIN = 3.0
MPJPE_BAND_MM = (40.0, 150.0)
_IDENTITY_6D = torch.tensor([1.0, 0.0, 0.0, 0.0, 1.0, 0.0])


class FrameRegressor(nn.Module):
    """Features (…, D) → 6D pose (…, 24, 6) around the identity and betas (…, 10)."""

    def __init__(self, feature_dim: int, hidden: int = 1024) -> None:
        super().__init__()
        self.net = nn.Sequential(
            nn.Linear(feature_dim, hidden),
            nn.ReLU(),
            nn.Linear(hidden, hidden),
            nn.ReLU(),
            nn.Linear(hidden, 24 * 6 + 10),
        )

    def forward(self, x: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        out = self.net(x)
        rot6d = out[..., :144].unflatten(-1, (24, 6)) + _IDENTITY_6D
        return rot6d, out[..., 144:]


def _stack(sequences: list[VideoSequence]) -> dict[str, torch.Tensor]:
    """All frames of 3D sequences as training tensors."""
    return {
        "features": torch.from_numpy(np.concatenate([s.features for s in sequences])),
        "pose": torch.from_numpy(np.concatenate([s.pose for s in sequences])).view(-1, 24, 3),
        "betas": torch.from_numpy(np.concatenate([s.betas for s in sequences])),
    }


def _centred(joints: torch.Tensor) -> torch.Tensor:
    return joints - joints[..., 2:4, :].mean(dim=-2, keepdim=True)


def train(
    model: FrameRegressor,
    body: BodyModel,
    data: dict,
    steps: int,
    max_seconds: float,
    seed: int,
    lr: float,
) -> tuple[int, float]:
    """Adam on rotation-matrix MSE + pelvis-centred common-14 joint MSE, batches of 256 frames,
    for ``steps`` steps (or until ``max_seconds``); returns (steps done, seconds)."""
    gen = torch.Generator().manual_seed(seed)
    optimiser = torch.optim.Adam(model.parameters(), lr=lr)
    n = data["features"].shape[0]
    start, step = time.perf_counter(), 0
    while step < steps and time.perf_counter() - start < max_seconds:
        idx = torch.randint(0, n, (256,), generator=gen)
        rot6d, betas = model(data["features"][idx])
        rot = rot6d_to_rotmat(rot6d)
        with torch.no_grad():
            gt_rot = aa_to_rotmat(data["pose"][idx])
            gt_joints = _centred(body.common14(data["pose"][idx], data["betas"][idx]))
        joints = _centred(body.common14(rot, betas))
        loss = ((rot - gt_rot) ** 2).mean() + 10.0 * ((joints - gt_joints) ** 2).sum(-1).mean()
        loss = loss + 1e-3 * ((betas - data["betas"][idx]) ** 2).mean()
        optimiser.zero_grad()
        loss.backward()
        optimiser.step()
        step += 1
        if step % 500 == 0:
            log.info("step %d loss %.4f (%.0f s)", step, loss.item(), time.perf_counter() - start)
    return step, time.perf_counter() - start


def moving_average(joints: np.ndarray, frames: int) -> np.ndarray:
    """Centred moving average over time (T, J, 3), edges padded by repetition."""
    pad = frames // 2
    padded = np.concatenate([np.repeat(joints[:1], pad, 0), joints, np.repeat(joints[-1:], pad, 0)])
    kernel = np.ones(frames) / frames
    return np.apply_along_axis(lambda x: np.convolve(x, kernel, mode="valid"), 0, padded)


@torch.no_grad()
def evaluate(model: FrameRegressor, body: BodyModel, sequences: list[VideoSequence]) -> dict:
    """Frame-weighted figures over ``sequences``, raw and smoothed."""
    rows: dict[str, list[np.ndarray]] = {
        k: [] for k in ("mpjpe", "pa", "acc", "mpjpe_s", "pa_s", "acc_s", "occ")
    }
    for seq in sequences:
        rot6d, betas = model(torch.from_numpy(np.array(seq.features)))
        pred = body.common14(rot6d_to_rotmat(rot6d), betas).numpy()
        gt = seq.joints3d
        smooth = moving_average(pred, SMOOTH_FRAMES)
        rows["mpjpe"].append(mpjpe_per_frame(pred, gt))
        rows["pa"].append(pa_mpjpe_per_frame(pred, gt))
        rows["acc"].append(accel_error_per_frame(pred, gt))
        rows["mpjpe_s"].append(mpjpe_per_frame(smooth, gt))
        rows["pa_s"].append(pa_mpjpe_per_frame(smooth, gt))
        rows["acc_s"].append(accel_error_per_frame(smooth, gt))
        rows["occ"].append(seq.occluded.any(axis=1))
    cat = {k: np.concatenate(v) for k, v in rows.items()}
    occ = cat["occ"]
    return {
        "frames": int(cat["mpjpe"].size),
        "mpjpe": float(cat["mpjpe"].mean()),
        "pa_mpjpe": float(cat["pa"].mean()),
        "acc_err": float(cat["acc"].mean()),
        "mpjpe_smoothed": float(cat["mpjpe_s"].mean()),
        "pa_mpjpe_smoothed": float(cat["pa_s"].mean()),
        "acc_err_smoothed": float(cat["acc_s"].mean()),
        "occluded_fraction": float(occ.mean()),
        "mpjpe_occluded": float(cat["mpjpe"][occ].mean()) if occ.any() else float("nan"),
        "mpjpe_visible": float(cat["mpjpe"][~occ].mean()),
    }


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--steps", type=int, default=1500, help="training steps (256 frames)")
    parser.add_argument("--max-seconds", type=float, default=600.0, help="time cap on training")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--threads", type=int, default=1, help="torch intra-op threads")
    parser.add_argument("--lr", type=float, default=1e-3)
    parser.add_argument("overrides", nargs="*", help="Hydra overrides, e.g. video.feature_dim=2048")
    args = parser.parse_args()
    logging.basicConfig(level=logging.INFO, format="%(name)s: %(message)s")
    torch.manual_seed(args.seed)
    # One intra-op thread: on a shared 2-core machine torch's thread pool is ~6× slower.
    torch.set_num_threads(args.threads)
    with initialize_config_dir(config_dir=str(ROOT / "conf"), version_base=None):
        cfg = compose("config", overrides=[f"paths.root_dir={ROOT}", *args.overrides])
    body = BodyModel.builtin()
    train_parts = video_split(cfg, "train")
    sequences = [s for p in train_parts.values() if p.has_3d for s in p.sequences]
    data = _stack(sequences)
    model = FrameRegressor(data["features"].shape[1])
    steps, seconds = train(model, body, data, args.steps, args.max_seconds, args.seed, args.lr)
    log.info("trained %d steps on %d frames in %.0f s", steps, data["features"].shape[0], seconds)
    model.eval()
    test_parts = video_split(cfg, "test")
    ok = True
    print(
        f"\nFrame-wise MLP, D={cfg.video.feature_dim}, {steps} steps ({seconds:.0f} s), "
        f"test split; mm, ACC-ERR mm/frame²"
    )
    header = (
        "flavour",
        "frames",
        "MPJPE",
        "PA-MPJPE",
        "ACC-ERR",
        "MA5 MPJPE",
        "MA5 PA",
        "MA5 ACC-ERR",
        "ratio",
        "MPJPE occl.",
        "MPJPE vis.",
        "occl. %",
    )
    print(" | ".join(header))
    for name, part in test_parts.items():
        r = evaluate(model, body, part.sequences)
        ratio = r["acc_err"] / r["acc_err_smoothed"]
        print(
            f"{name} | {r['frames']} | {r['mpjpe']:.1f} | {r['pa_mpjpe']:.1f} | "
            f"{r['acc_err']:.1f} | {r['mpjpe_smoothed']:.1f} | {r['pa_mpjpe_smoothed']:.1f} | "
            f"{r['acc_err_smoothed']:.1f} | {ratio:.1f}× | {r['mpjpe_occluded']:.1f} | "
            f"{r['mpjpe_visible']:.1f} | {100 * r['occluded_fraction']:.0f}"
        )
        if name == "wild":
            in_band = MPJPE_BAND_MM[0] <= r["mpjpe"] <= MPJPE_BAND_MM[1]
            ok = ratio >= ACC_RATIO_MIN and in_band
            print(
                f"  wild: ACC-ERR ratio {ratio:.2f} (need ≥ {ACC_RATIO_MIN}), MPJPE "
                f"{r['mpjpe']:.1f} mm (need {MPJPE_BAND_MM[0]:.0f}–{MPJPE_BAND_MM[1]:.0f}) → "
                f"{'PASS' if ok else 'FAIL'}"
            )
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
