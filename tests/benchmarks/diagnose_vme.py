"""Where MEVA's chain loses the motion (issue #20): E_motion's codes against the VAE's own.

On the ground-truth windows of a split of the video benchmark (non-overlapping windows of the
model's W frames from each 3D sequence with SMPL labels), for a trained video artifact:

1. **Codes.** E_motion's code z_E (from the window's features) against the frozen VAE
   encoder's μ (from the window's ground-truth 6D pose), and its posterior σ: norms, the
   per-dimension spread across windows (mean over dimensions of the std over windows), the
   spread of z_E − μ̄ along μ's own principal directions, the cosine and relative distance of
   z_E to the same window's μ, and "off the manifold": the nearest training-window μ, in units of
   the posterior σ (the noise the decoder was trained with), against μ's own nearest neighbour.
2. **Decoded motion.** The within-window motion (``meva.evaluation.motion``: error about each
   window's own mean against the ground truth's, mm; the ground truth's motion beside it) of the
   decoder fed μ, fed z_E (the VME), and of a static pose (= the ground truth's motion).
3. **Motion in the latent space.** The decoded motion *amount* (joints' mean distance from their
   window mean, mm) of the decoder fed prior samples N(0, I), samples matching μ's aggregate
   mean and spread, the μ's of the most- and the least-moving quarter of the windows, the centroid
   μ̄, z_E, and μ̄ + α (μ − μ̄) for a few α (how motion grows away from the centre).

Poses go through the body with the ground-truth betas (so only the pose differs); joints are
common-14, pelvis-aligned. Everything runs on the CPU in a minute.

    PYTHONPATH=src python tests/benchmarks/diagnose_vme.py runs/video/<key>/model.pt \
        [--split val] [--train-codes 400] [hydra overrides of the run ...]
    # a running stage: its checkpoint, rebuilt from the run's overrides
    PYTHONPATH=src python tests/benchmarks/diagnose_vme.py \
        runs/video/<key>/checkpoints/last.ckpt +ablation=latent_match

Prints Markdown tables (docs/models.md quotes them). Not collected by pytest.
"""

from __future__ import annotations

import argparse
import logging
import sys
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import torch
from hydra import compose, initialize_config_dir
from omegaconf import OmegaConf

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "src"))

from meva.evaluation.motion import MotionTally, reproduced_share  # noqa: E402
from meva.geometry.body import BodyModel, build_body_model  # noqa: E402
from meva.geometry.rotations import aa_to_rot6d, rot6d_to_rotmat  # noqa: E402
from meva.models.meva import MEVA  # noqa: E402
from meva.models.vae import MotionVAE  # noqa: E402
from meva.training.video_model import build_video_model, load_video_model  # noqa: E402
from meva.video.dataset import VideoSequence  # noqa: E402
from meva.video.sources import video_split  # noqa: E402

log = logging.getLogger("diagnose_vme")
ALPHAS = (0.0, 0.5, 1.0, 2.0, 3.0)


def _windows(sequences: Sequence[VideoSequence], window: int) -> dict[str, torch.Tensor]:
    """Non-overlapping whole windows of every sequence with SMPL labels: ``features``
    (N, W, D), ``rot6d`` (N, W, 144) ground truth, ``betas`` (N, W, 10), ``joints`` (N, W, 14, 3)
    ground-truth common-14 (metres)."""
    out: dict[str, list[np.ndarray]] = {"features": [], "pose": [], "betas": [], "joints": []}
    for seq in sequences:
        if seq.pose is None or seq.betas is None or seq.joints3d is None:
            continue
        for start in range(0, seq.num_frames - window + 1, window):
            cut = slice(start, start + window)
            out["features"].append(seq.features[cut])
            out["pose"].append(seq.pose[cut])
            out["betas"].append(seq.betas[cut])
            out["joints"].append(seq.joints3d[cut])
    if not out["pose"]:
        raise SystemExit(f"no sequence of {window}+ frames with SMPL labels in the split")
    t = {k: torch.from_numpy(np.stack(v).astype(np.float32)) for k, v in out.items()}
    N, W = t["pose"].shape[:2]
    t["rot6d"] = aa_to_rot6d(t.pop("pose").reshape(N, W, 24, 3)).reshape(N, W, 144)
    return t


def _joints(body: BodyModel, rot6d: torch.Tensor, betas: torch.Tensor) -> np.ndarray:
    """(N, W, 144) 6D poses with betas (N, W, 10) → common-14 joints (N, W, 14, 3) metres."""
    N, W, _ = rot6d.shape
    rotmat = rot6d_to_rotmat(rot6d.reshape(N, W, 24, 6))
    return body.common14(rotmat, betas).numpy()


def _motion(pred: np.ndarray, gt: np.ndarray) -> tuple[float, float]:
    """(motion error, ground-truth motion) in mm over windows, each window one segment."""
    tally = MotionTally()
    for p, g in zip(pred, gt, strict=True):
        tally.add(p, g, [(0, len(g))])
    return tally.motion_error, tally.gt_motion


def _amount(joints: np.ndarray) -> float:
    """Mean over windows, frames and joints of the pelvis-aligned distance from the window
    mean, mm (the motion a decoded window has, whatever the ground truth)."""
    pelvis = joints[..., 2:4, :].mean(axis=-2, keepdims=True)
    j = joints - pelvis
    return float(np.linalg.norm(j - j.mean(axis=1, keepdims=True), axis=-1).mean() * 1000.0)


@torch.no_grad()
def _codes(model: MEVA, w: dict[str, torch.Tensor]) -> dict[str, torch.Tensor]:
    """E_motion's z_E, the VAE's μ and σ, and the two decodings (6D) for the windows ``w``."""
    model.eval()
    step = model.ste(w["features"]) if model.ste is not None else w["features"]
    z = model.motion_code(step)
    mu, logvar = model.vae.encode(w["rot6d"])
    W = w["rot6d"].shape[1]
    return {"z": z, "mu": mu, "sigma": torch.exp(0.5 * logvar),
            "vme": model.decode_motion(z, W), "dec_mu": model.decode_motion(mu, W)}  # fmt: skip


def _nearest(a: torch.Tensor, b: torch.Tensor, scale: torch.Tensor, same: bool) -> float:
    """Mean over rows of a of the distance (per-dimension scaled, RMS over dims) to the nearest
    row of b; ``same``: a is b, skip the row itself."""
    d = torch.cdist(a / scale, b / scale) / a.shape[1] ** 0.5
    if same:
        d.fill_diagonal_(float("inf"))
    return float(d.min(dim=1).values.mean())


def code_table(c: dict[str, torch.Tensor], train_mu: torch.Tensor, sigma: torch.Tensor) -> str:
    """Markdown: statistics of z_E against μ (section 1 of the module docstring)."""
    z, mu = c["z"].double(), c["mu"].double()
    centre = train_mu.double().mean(0)
    _, s, v = torch.linalg.svd(train_mu.double() - centre, full_matrices=False)
    top = v[:8].T  # μ's 8 leading principal directions
    rows = [
        ("mean ‖code‖", z.norm(dim=1).mean(), mu.norm(dim=1).mean()),
        ("mean ‖code − μ̄_train‖", (z - centre).norm(dim=1).mean(),
         (mu - centre).norm(dim=1).mean()),
        ("per-dim spread (std over windows, mean over dims)", z.std(0).mean(), mu.std(0).mean()),
        ("spread along μ's 8 leading directions (RMS)", ((z - centre) @ top).std(0).pow(2)
         .mean().sqrt(), ((mu - centre) @ top).std(0).pow(2).mean().sqrt()),
        ("nearest training μ, in posterior σ (RMS over dims)",
         _nearest(z, train_mu.double(), sigma, False), _nearest(mu, train_mu.double(), sigma,
                                                                False)),
    ]  # fmt: skip
    lines = ["| statistic | E_motion z_E | VAE μ |", "|---|---|---|"]
    lines += [f"| {name} | {float(a):.3f} | {float(b):.3f} |" for name, a, b in rows]
    cos = torch.nn.functional.cosine_similarity(z - centre, mu - centre, dim=1).mean()
    rel = ((z - mu).norm(dim=1) / (mu - centre).norm(dim=1)).mean()
    lines += [
        "",
        f"- same window: cosine(z_E − μ̄, μ − μ̄) = {float(cos):.3f}; ‖z_E − μ‖ / ‖μ − μ̄‖ = "
        f"{float(rel):.3f}",
        f"- posterior σ: mean {float(c['sigma'].mean()):.3f} (the decoder saw μ + σ·ε in "
        f"training); μ's singular values (top 4) {[round(float(x), 2) for x in s[:4]]}",
    ]
    return "\n".join(lines)


@torch.no_grad()
def motion_table(
    body: BodyModel, model: MEVA, c: dict[str, torch.Tensor], w: dict[str, torch.Tensor],
    train_mu: torch.Tensor, seed: int = 0,
) -> str:  # fmt: skip
    """Markdown: within-window motion of decode(μ), of μ shrunk to the centre or perturbed (how
    exact a code must be), of the VME and of a static pose (section 2)."""
    gt = w["joints"].numpy()
    gt_body = _joints(body, w["rot6d"], w["betas"])  # the body's joints of the label pose
    static = np.repeat(gt_body.mean(axis=1, keepdims=True), gt_body.shape[1], axis=1)
    W = w["rot6d"].shape[1]
    mu, centre, spread = c["mu"], train_mu.mean(0), train_mu.std(0)
    gen = torch.Generator().manual_seed(seed)
    noise = torch.randn(mu.shape, generator=gen) * spread  # μ's own per-dimension spread

    def decoded(z: torch.Tensor) -> np.ndarray:
        return _joints(body, model.decode_motion(z.float(), W), w["betas"])

    inputs = [
        ("static pose", static),
        ("VAE μ of the ground-truth window", _joints(body, c["dec_mu"], w["betas"])),
        ("μ̄ + 0.5·(μ − μ̄) (μ halfway to the centre)", decoded(centre + 0.5 * (mu - centre))),
    ]
    inputs += [
        (f"μ + {r:g}·ε, ε ~ N(0, diag spread²) of training μ", decoded(mu + r * noise))
        for r in (0.1, 0.25, 0.5)
    ]
    inputs += [("E_motion z_E (the VME)", _joints(body, c["vme"], w["betas"])),
               ("ground truth through the body", gt_body)]  # fmt: skip
    lines = ["| decoder input | motion error (mm) | GT motion (mm) | reproduced |",
             "|---|---|---|---|"]  # fmt: skip
    for name, joints in inputs:
        err, gtm = _motion(joints, gt)
        lines.append(
            f"| {name} | {err:.1f} | {gtm:.1f} | {100 * reproduced_share(err, gtm):.0f} % |"
        )
    return "\n".join(lines)


@torch.no_grad()
def latent_table(
    body: BodyModel, model: MEVA, c: dict[str, torch.Tensor], w: dict[str, torch.Tensor],
    train_mu: torch.Tensor, seed: int = 0,
) -> str:  # fmt: skip
    """Markdown: decoded motion amount across the latent space (section 3)."""
    W = w["rot6d"].shape[1]
    betas = w["betas"][:, :1].expand(-1, W, -1).mean(0, keepdim=True)
    gen = torch.Generator().manual_seed(seed)
    n = 256
    centre, spread = train_mu.mean(0), train_mu.std(0)

    def amount(z: torch.Tensor) -> float:
        x = model.decode_motion(z.float(), W)
        return _amount(_joints(body, x, betas.expand(len(z), -1, -1)))

    gt_motion = _amount(w["joints"].numpy())
    per_window = np.array([_amount(j[None]) for j in w["joints"].numpy()])
    low, high = np.quantile(per_window, [0.25, 0.75])
    mu = c["mu"]
    rows = [
        ("ground truth (for scale)", gt_motion),
        ("prior samples N(0, I)", amount(torch.randn(n, mu.shape[1], generator=gen))),
        ("samples N(μ̄, diag spread²) of training μ", amount(
            centre + spread * torch.randn(n, mu.shape[1], generator=gen))),
        (f"μ of the most-moving quarter (GT {per_window[per_window >= high].mean():.1f})",
         amount(mu[torch.from_numpy(per_window >= high)])),
        (f"μ of the least-moving quarter (GT {per_window[per_window <= low].mean():.1f})",
         amount(mu[torch.from_numpy(per_window <= low)])),
        ("E_motion z_E", amount(c["z"])),
    ]  # fmt: skip
    rows += [(f"μ̄ + {a:g}·(μ − μ̄)", amount(centre + a * (mu - centre))) for a in ALPHAS]
    rows += [(f"μ̄ + {a:g}·(z_E − μ̄)", amount(centre + a * (c["z"] - centre)))
             for a in ALPHAS[2:]]  # fmt: skip
    lines = ["| decoder input | decoded motion (mm) |", "|---|---|"]
    lines += [f"| {name} | {value:.1f} |" for name, value in rows]
    return "\n".join(lines)


def _load(path: Path, cfg, body: BodyModel) -> MEVA:
    """A video artifact's ``model.pt``, or a training checkpoint (``*.ckpt``, e.g. a running
    stage's ``checkpoints/last.ckpt``) rebuilt from the run's config (give its overrides)."""
    if path.suffix != ".ckpt":
        return load_video_model(path, body)[0]
    model_cfg = OmegaConf.to_container(cfg.model, resolve=True)
    vae = MotionVAE(**OmegaConf.to_container(cfg.vae.model, resolve=True))
    model = build_video_model(model_cfg, int(cfg.video.feature_dim), body, vae)
    state = torch.load(path, map_location="cpu", weights_only=True)["state_dict"]
    model.load_state_dict({k.removeprefix("model."): v for k, v in state.items()
                           if k.startswith("model.")})  # fmt: skip
    return model


def _cfg(overrides: Sequence[str]):
    with initialize_config_dir(str(ROOT / "conf"), version_base="1.3"):
        return compose("config", overrides=list(overrides))


def main(argv: Sequence[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("model", type=Path,
                        help="a video artifact's model.pt (MEVA), or a *.ckpt")  # fmt: skip
    parser.add_argument("--split", default="val", help="the split whose windows are measured")
    parser.add_argument("--train-codes", type=int, default=400,
                        help="training windows whose μ define the manifold")  # fmt: skip
    parser.add_argument("overrides", nargs="*", help="hydra overrides of the run")
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(message)s")
    torch.manual_seed(0)
    cfg = _cfg(args.overrides)
    body = build_body_model(**OmegaConf.to_container(cfg.body, resolve=True))
    model = _load(args.model, cfg, body)
    if not isinstance(model, MEVA):
        raise SystemExit(f"{args.model}: not a MEVA model")
    W = model.seqlen
    train = _windows([s for p in video_split(cfg, "train").values() for s in p.sequences], W)
    keep = np.unique(np.linspace(0, len(train["rot6d"]) - 1, args.train_codes).round())
    train = {k: v[torch.from_numpy(keep.astype(np.int64))] for k, v in train.items()}
    train_codes = _codes(model, train)
    for name, part in video_split(cfg, args.split).items():
        w = _windows(part.sequences, W)
        c = _codes(model, w)
        sigma = train_codes["sigma"].double().mean(0)
        print(f"\n## {args.split} / {name}: {len(w['rot6d'])} windows of {W} frames\n")
        print(code_table(c, train_codes["mu"], sigma) + "\n")
        print(motion_table(body, model, c, w, train_codes["mu"]) + "\n")
        print(latent_table(body, model, c, w, train_codes["mu"]))
    tz, tmu = train_codes["z"], train_codes["mu"]
    rel = float(((tz - tmu).norm(dim=1) / (tmu - tmu.mean(0)).norm(dim=1)).mean())
    print(f"\n(training-window μ's: {len(keep)}; on them E_motion's ‖z_E − μ‖ / ‖μ − μ̄‖ = "
          f"{rel:.3f})")  # fmt: skip


if __name__ == "__main__":
    main()
