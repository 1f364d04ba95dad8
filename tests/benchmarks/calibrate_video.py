"""Calibration of the simulated video benchmark against SPIN, the frame-wise anchor of the paper.

Trains a frame-wise baseline — an MLP from one frame's features to the SMPL pose (6D) and shape,
joints through the body model — on the 3D datasets of the ``train`` split for a fixed number of
steps (about 1–2 minutes on one CPU thread at D = 256; deterministic for a seed), then evaluates it
on the ``test`` split's flavours, raw and after a centred 5-frame moving average (MA5) of its
joints. The benchmark is calibrated when the baseline errs like SPIN, the frame-wise model whose
features VIBE and MEVA read (paper Table 2): on ``wild`` (the 3DPW stand-in) MPJPE 97 ± 10 mm,
PA-MPJPE 59 ± 6 mm and ACC-ERR 30 ± 5 mm/frame² (SPIN on 3DPW: 96.9 / 59.2 / 29.8), on
``studio`` (the H3.6M stand-in) PA-MPJPE 41 ± 6 mm (SPIN on H3.6M: 41.1). Only this baseline
calibrates the benchmark, never MEVA or VIBE (their outcome is the finding).

Seed ``s`` draws the baseline's initialisation and batches; the benchmark is the configured one
(``video.seed``, 0 by default, as every experiment uses it). ``--draws 0,1`` also films other
draws of the benchmark (``video.seed``) to show how much the test set's draw moves the figures.

    python tests/benchmarks/calibrate_video.py                         # seeds 0 1 at D = 256
    python tests/benchmarks/calibrate_video.py --widths 256,2048 \\
        --card reports/benchmark_calibration.md                         # the committed card

Prints the figures and exits non-zero when a row leaves a band. ``--card`` writes the Markdown
calibration card (the noise knobs, the baseline's numbers raw and MA5, the anchors beside them).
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
from omegaconf import DictConfig, OmegaConf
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
# (flavour, metric) → (anchor, half-width of the band, what the anchor is): paper Table 2.
BANDS: dict[tuple[str, str], tuple[float, float, str]] = {
    ("wild", "mpjpe"): (97.0, 10.0, "SPIN on 3DPW 96.9"),
    ("wild", "pa_mpjpe"): (59.0, 6.0, "SPIN on 3DPW 59.2"),
    ("wild", "acc_err"): (30.0, 5.0, "SPIN on 3DPW 29.8"),
    ("studio", "pa_mpjpe"): (41.0, 6.0, "SPIN on H3.6M 41.1"),
}
METRICS = ("mpjpe", "pa_mpjpe", "acc_err")
LABELS = {"mpjpe": "MPJPE", "pa_mpjpe": "PA-MPJPE", "acc_err": "ACC-ERR"}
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


def in_band(flavour: str, metric: str, value: float) -> bool | None:
    """Whether ``value`` lies in the anchor's band; None where that metric has no anchor."""
    band = BANDS.get((flavour, metric))
    if band is None:
        return None
    anchor, half, _ = band
    return abs(value - anchor) <= half


def calibrate(
    overrides: list[str], width: int, draw: int | None, seed: int, args: argparse.Namespace
) -> tuple[DictConfig, dict[str, dict]]:
    """Train the baseline for one (width, benchmark draw, seed) and evaluate it on every test
    flavour; ``draw`` None keeps the configured ``video.seed``."""
    with initialize_config_dir(config_dir=str(ROOT / "conf"), version_base=None):
        cfg = compose(
            "config",
            overrides=[
                f"paths.root_dir={ROOT}",
                *overrides,
                f"video.feature_dim={width}",
                *([] if draw is None else [f"video.seed={draw}"]),
            ],
        )
    torch.manual_seed(seed)
    body = BodyModel.builtin()
    train_parts = video_split(cfg, "train")
    data = _stack([s for p in train_parts.values() if p.has_3d for s in p.sequences])
    model = FrameRegressor(data["features"].shape[1])
    steps, seconds = train(model, body, data, args.steps, args.max_seconds, seed, args.lr)
    log.info(
        "D=%d seed %d: %d steps on %d frames in %.0f s",
        width,
        seed,
        steps,
        data["features"].shape[0],
        seconds,
    )
    model.eval()
    results = {
        name: {**evaluate(model, body, part.sequences), "steps": steps, "seconds": seconds}
        for name, part in video_split(cfg, "test").items()
    }
    return cfg, results


def _row(width: int, draw: int, seed: int, flavour: str, r: dict) -> tuple[list[str], bool]:
    """One table row (Markdown cells, figures outside their band marked ✗, inside ✓) and
    whether every anchored metric of it is in its band."""
    cells, ok = [str(width), str(draw), str(seed), flavour], True
    for metric in METRICS:
        verdict = in_band(flavour, metric, r[metric])
        ok = ok and verdict is not False
        mark = {True: " ✓", False: " ✗", None: ""}[verdict]
        cells.append(f"{r[metric]:.1f}{mark}")
    cells += [f"{r[m + '_smoothed']:.1f}" for m in METRICS]
    cells += [
        f"{r['acc_err'] / r['mpjpe']:.2f}",
        f"{r['acc_err'] / r['acc_err_smoothed']:.1f}×",
        f"{r['mpjpe_occluded']:.1f} / {r['mpjpe_visible']:.1f}",
        f"{100 * r['occluded_fraction']:.0f}",
    ]
    return cells, ok


HEADER = (
    "D",
    "video.seed",
    "seed",
    "test",
    "MPJPE",
    "PA-MPJPE",
    "ACC-ERR",
    "MA5 MPJPE",
    "MA5 PA-MPJPE",
    "MA5 ACC-ERR",
    "ACC-ERR / MPJPE",
    "raw / MA5 ACC-ERR",
    "MPJPE occluded / visible",
    "occluded %",
)


def _markdown(rows: list[list[str]]) -> str:
    lines = ["| " + " | ".join(HEADER) + " |", "|" + "---|" * len(HEADER)]
    return "\n".join([*lines, *("| " + " | ".join(r) + " |" for r in rows)])


def _knobs(cfg: DictConfig) -> str:
    """The calibrated corruption of every flavour as YAML (conf/video/synthetic.yaml's keys)."""
    knobs: dict = {
        name: {
            "noise": flavour.noise,
            "occlusion": flavour.occlusion,
            "appearance_strength": flavour.appearance_strength,
        }
        for name, flavour in cfg.video.flavours.items()
    }
    reference = cfg.video.noise_reference_dim
    return OmegaConf.to_yaml(
        OmegaConf.create({"noise_reference_dim": reference, "flavours": knobs})
    )


def write_card(
    path: Path, cfg: DictConfig, rows: list[list[str]], all_ok: bool, argv: list[str], args
) -> None:
    """The calibration card: knobs, the baseline's figures beside SPIN's, the verdict."""
    anchors = "\n".join(
        f"| `{flavour}` | {LABELS[metric]} | {anchor:.0f} ± {half:.0f} | {what} |"
        for (flavour, metric), (anchor, half, what) in BANDS.items()
    )
    verdict = "every row in its bands" if all_ok else "a row leaves its band"
    text = f"""# Benchmark calibration card

The simulated benchmark (`video=synthetic`, docs/video.md) is calibrated to err like **SPIN**,
the frame-wise model whose features VIBE and MEVA read: a frame-wise baseline (an MLP from one
frame's features to the SMPL pose and shape, {args.steps} steps of 256 frames on the train
split's 3D datasets) must land in SPIN's bands on the test split. Only this baseline calibrates
the benchmark — never MEVA or VIBE, whose comparison on it is the finding.

Produced by `python tests/benchmarks/calibrate_video.py {" ".join(argv)}`
(torch {torch.__version__}, {args.threads} thread(s); every figure is deterministic for its
seeds: `video.seed` draws the benchmark, `seed` the baseline's initialisation and batches).
Common-14 joints, hip midpoint aligned, mm; ACC-ERR in mm/frame² at 30 fps, frame-weighted
over 16 sequences × 300 frames per flavour; MA5 = the same predictions after a centred
5-frame moving average.

## Anchors (paper Table 2)

| test | metric | band | anchor |
|---|---|---|---|
{anchors}

For scale, HMR on 3DPW: 130.0 / 76.7 / 37.4 (ACC-ERR / MPJPE 0.29); SPIN's ratio is 0.31.

## The frame-wise baseline

{_markdown(rows)}

✓ / ✗: inside / outside the anchor's band. **Verdict: {verdict}.**

## The knobs (`conf/video/synthetic.yaml`)

White per-frame std `noise.<channel>`, the AR(1) component `noise.correlated.<channel>`
(std `amplitude`, correlation time `frames`; docs/video.md gives the formulas), occlusion
segments and the per-sequence appearance code. The feature channel's two stds are given at
`noise_reference_dim` features and multiplied by √(D / `noise_reference_dim`) at width D (×2.83
at D = 2048), so that one setting holds both widths in the bands:

```yaml
{_knobs(cfg).rstrip()}
```
"""
    path.write_text(text, encoding="utf-8")
    log.info("wrote %s", path)


def _ints(text: str) -> list[int]:
    """A comma-separated list of integers (an option value: ``0,1``)."""
    try:
        return [int(part) for part in text.split(",")]
    except ValueError:
        message = f"expected comma-separated integers, got {text!r}"
        raise argparse.ArgumentTypeError(message) from None


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--steps", type=int, default=1500, help="training steps (256 frames)")
    parser.add_argument("--max-seconds", type=float, default=900.0, help="time cap on training")
    parser.add_argument("--seeds", type=_ints, default=[0, 1], help="comma-separated, e.g. 0,1")
    parser.add_argument(
        "--draws", type=_ints, help="benchmark draws video.seed (default: as configured)"
    )
    parser.add_argument("--widths", type=_ints, default=[256], help="feature widths D: 256,2048")
    parser.add_argument("--threads", type=int, default=1, help="torch intra-op threads")
    parser.add_argument("--lr", type=float, default=1e-3)
    parser.add_argument("--card", type=Path, help="write the Markdown calibration card here")
    parser.add_argument("overrides", nargs="*", help="Hydra overrides, e.g. video.flavours=…")
    argv = sys.argv[1:]
    args = parser.parse_args()
    logging.basicConfig(level=logging.INFO, format="%(name)s: %(message)s")
    # One intra-op thread: on a shared 2-core machine torch's thread pool is ~6× slower.
    torch.set_num_threads(args.threads)
    rows, all_ok, cfg = [], True, None
    for width in args.widths:
        for draw in args.draws or [None]:
            for seed in args.seeds:
                cfg, results = calibrate(args.overrides, width, draw, seed, args)
                for flavour, r in results.items():
                    cells, ok = _row(width, int(cfg.video.seed), seed, flavour, r)
                    rows.append(cells)
                    all_ok = all_ok and ok
                    print(" | ".join(cells), flush=True)
    print("\n" + _markdown(rows))
    print(f"\n{'PASS' if all_ok else 'FAIL'}: every anchored figure in its band = {all_ok}")
    if args.card is not None:
        write_card(args.card, cfg, rows, all_ok, argv, args)
    return 0 if all_ok else 1


if __name__ == "__main__":
    sys.exit(main())
