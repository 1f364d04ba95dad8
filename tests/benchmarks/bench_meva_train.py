"""Training throughput of MEVA at the paper's sizes against the original's structure.

    python tests/benchmarks/bench_meva_train.py [--pairs 5] [--batch 8] [--frames 90]
                                                [--precision auto|fp32|bf16-mixed]

Both run the same training step on the same weights: forward, :class:`VideoLoss` (2D, 3D,
pose, shape on a mixed batch: int(0.6·B) 2D-only windows, the rest with every label), backward
and an Adam step over the trainable parameters (58.7 M: STE, E_motion, MRR; the VAErecV2
decoder is frozen). D = 2048, VAE 512/512, W = 90 (MEVA_REFERENCE §3). Ours steps torch's
fused Adam, the reference the default one (a loop over the parameters), as the original.

The reference is written as the original is (``meva_model.py`` on top of DLow's RNN):
``nn.GRU`` autograd for STE and E_motion, the decoder stepped by hand with an ``nn.GRUCell`` on
``[x_{t−1}, z]`` concatenated at every one of its W steps (then truncated to T), the regressor
concatenating [feature, pose, shape, camera] at every iteration, and the body's full skinning
(the original's SMPL forward always computes the 6890 vertices; the built-in body has 3504).
Ours: the fused GRU training path, the fused decoder (no per-step autograd), fc1's feature
share computed once, joints by forward kinematics only. Before timing, the script checks that
both give the same joints and the same loss.

Single steps alternate between the two so that load from other processes hits both alike; the
script reports each one's frames/s (from its median step time) and the median of the per-pair
speed-ups (ours / reference). The machine is shared, so it also reports the process's CPU time
per step (with more than one thread it includes the threads' busy waiting).

Ours runs at ``--precision`` (``auto``: bf16-mixed where the CPU has native bf16, as training
does: autocast around forward and loss, as Lightning's ``bf16-mixed``); the reference stays fp32.
Both are also given as a fraction of the machine's GEMM peak measured in the same run
(``machine_peak.py``).
"""

from __future__ import annotations

import argparse
import logging
import statistics
import time

from meva.third_party_notices import silence_third_party_notices

silence_third_party_notices()

import torch  # noqa: E402
from machine_peak import count_flops, log_fraction, measure_peaks  # noqa: E402
from tqdm import tqdm  # noqa: E402

from meva.geometry.body import BodyModel  # noqa: E402
from meva.geometry.rotations import rot6d_to_rotmat  # noqa: E402
from meva.models.meva import MEVA, build_meva  # noqa: E402
from meva.models.projection import project_to_crop  # noqa: E402
from meva.models.vae import MotionVAE  # noqa: E402
from meva.precision import PRECISIONS, inference_precision, resolve_precision  # noqa: E402
from meva.training.optim import adam_optimizer  # noqa: E402
from meva.training.video_losses import VideoLoss  # noqa: E402

log = logging.getLogger("bench_meva_train")

FEATURE_DIM = 2048
STE = {"hidden_size": 1024, "num_layers": 2, "bidirectional": True, "activation": "tanh",
       "linear": True, "residual": True}  # fmt: skip
E_MOTION = {**STE, "hidden_size": 512, "residual": False, "pooling": "mean"}
MRR = {"hidden_dim": 1024, "n_iter": 3, "dropout": 0.5, "activation": "none", "head_gain": 0.01}


def paper_meva(body: BodyModel) -> MEVA:
    """MEVA at the paper's sizes on a frozen (randomly initialised) VAErecV2."""
    torch.manual_seed(0)
    return build_meva(FEATURE_DIM, MotionVAE(), body, 90, use_ste=True, use_mrr=True,
                      pretrained_vae=True, encoder=STE, motion_encoder=E_MOTION,
                      regressor=MRR)  # fmt: skip


def reference_forward(model: MEVA, features: torch.Tensor) -> dict[str, torch.Tensor]:
    """The same network computed in the original's structure (see the module docstring)."""
    N, T, _ = features.shape
    x = features.transpose(0, 1)  # (T, N, D)
    ste, _ = model.ste.gru(x)
    ste = model.ste.linear(torch.tanh(ste)) + x
    hidden, _ = model.motion_encoder.gru(ste)
    z = model.motion_encoder.linear(torch.tanh(hidden)).mean(dim=0)
    vae = model.vae
    x_prev = vae.init_pose_out(vae.init_pose_mlp(z))
    h = z.new_zeros(N, vae.decoder_cell.hidden_size)
    decoded = []
    for _ in range(vae.window):  # the original always decodes t_total frames
        h = vae.decoder_cell(torch.cat([x_prev, z], dim=1), h)
        x_prev = vae.decoder_out(vae.decoder_mlp(h))
        decoded.append(x_prev)
    pose = torch.stack(decoded[:T], dim=1).reshape(N * T, -1)
    reg = model.regressor
    feats = ste.transpose(0, 1).reshape(N * T, -1)
    shape = model.mean_shape.expand(N * T, -1)
    cam = model.mean_cam.expand(N * T, -1)
    for _ in range(reg.n_iter):
        hidden = reg.drop1(reg.fc1(torch.cat([feats, pose, shape, cam], dim=1)))
        hidden = reg.drop2(reg.fc2(hidden))
        pose = pose + reg.decpose(hidden)
        shape = shape + reg.decshape(hidden)
        cam = cam + reg.deccam(hidden)
    rotmat = rot6d_to_rotmat(pose.reshape(N, T, 24, 6))
    shape, cam = shape.reshape(N, T, -1), cam.reshape(N, T, 3)
    model.body(rotmat, shape)  # the original's SMPL forward: full skinning, every frame
    joints = model.body.common14(rotmat, shape)
    return {"rotmat": rotmat, "shape": shape, "joints3d": joints,
            "kp2d": project_to_crop(joints, cam)}  # fmt: skip


def training_batch(batch: int, frames: int, seed: int = 0) -> dict[str, torch.Tensor]:
    """A mixed batch: the first int(0.6·B) windows 2D-only, the rest with 3D and SMPL labels."""
    g = torch.Generator().manual_seed(seed)
    n2d = int(batch * 0.6)
    labelled = torch.zeros(batch, frames)
    labelled[n2d:] = 1.0
    pose = 0.3 * torch.randn(batch, frames, 72, generator=g)
    return {
        "features": torch.randn(batch, frames, FEATURE_DIM, generator=g),
        "kp2d": torch.cat(
            [
                torch.rand(batch, frames, 14, 2, generator=g) * 2 - 1,
                torch.ones(batch, frames, 14, 1),
            ],
            dim=-1,
        ),
        "joints3d": 0.5 * torch.randn(batch, frames, 14, 3, generator=g),
        "pose": pose,
        "betas": torch.randn(batch, frames, 10, generator=g),
        "w_3d": labelled,
        "w_smpl": labelled,
    }


def _check_same_function(model: MEVA, batch: dict[str, torch.Tensor], loss: VideoLoss) -> None:
    model.eval()  # no dropout: both must agree exactly up to float rounding
    with torch.no_grad():
        ours = model(batch["features"][:2, :30], with_smpl24=False)
        ref = reference_forward(model, batch["features"][:2, :30])
    err = (ours["joints3d"] - ref["joints3d"]).abs().max().item()
    if err > 1e-4:
        raise AssertionError(f"ours and the reference disagree: max joint difference {err} m")
    small = {k: v[:2, :30] for k, v in batch.items()}
    a, b = loss(ours, small)[0].item(), loss(ref, small)[0].item()
    if abs(a - b) > 1e-4 * max(1.0, abs(b)):
        raise AssertionError(f"ours and the reference disagree on the loss: {a} vs {b}")
    log.info("Same function: max joint difference %.2e m, loss %.6f vs %.6f", err, a, b)
    model.train()


def main() -> None:
    """Run the benchmark and log the figures."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--pairs", type=int, default=5)
    parser.add_argument("--batch", type=int, default=8)
    parser.add_argument("--frames", type=int, default=90)
    parser.add_argument("--threads", type=int, default=0, help="torch threads (0: default)")
    parser.add_argument("--precision", choices=PRECISIONS, default="auto", help="ours only")
    args = parser.parse_args()
    logging.basicConfig(level=logging.INFO, format="%(message)s")
    if args.threads:
        torch.set_num_threads(args.threads)
    precision = resolve_precision(args.precision)
    peaks = measure_peaks()
    body = BodyModel.builtin()
    model = paper_meva(body)
    batch = training_batch(args.batch, args.frames)
    loss = VideoLoss()
    params = [p for p in model.parameters() if p.requires_grad]
    optimizers = {"ours": adam_optimizer(params, 5e-5, 0.0),  # torch's fused Adam
                  "reference": torch.optim.Adam(params, lr=5e-5)}  # fmt: skip
    log.info("MEVA at paper sizes: %.2f M trainable parameters; batch %d × %d frames, %d threads;"
             " ours at %s", sum(p.numel() for p in params) / 1e6, args.batch, args.frames,
             torch.get_num_threads(), precision)  # fmt: skip
    _check_same_function(model, batch, loss)

    def forward_backward(forward, at: str) -> None:
        """Forward and loss at precision ``at`` (autocast, as Lightning's), then backward."""
        with inference_precision(at):
            total, _ = loss(forward(batch["features"]), batch)
        total.backward()

    def step(forward, optimizer: torch.optim.Optimizer, at: str) -> tuple[float, float]:
        """One training step: (wall seconds, CPU seconds of this process)."""
        wall, cpu = time.perf_counter(), time.process_time()
        optimizer.zero_grad(set_to_none=True)
        forward_backward(forward, at)
        optimizer.step()
        return time.perf_counter() - wall, time.process_time() - cpu

    def ours_forward(features: torch.Tensor) -> dict[str, torch.Tensor]:
        return model(features, with_smpl24=False, with_pose_aa=False)  # as training calls it

    def ref_forward(features: torch.Tensor) -> dict[str, torch.Tensor]:
        return reference_forward(model, features)

    forwards = {"ours": ours_forward, "reference": ref_forward}
    precisions = {"ours": precision, "reference": "fp32"}
    for name in forwards:  # warm-up
        step(forwards[name], optimizers[name], precisions[name])
    flops = {name: count_flops(lambda name=name: forward_backward(forwards[name], precisions[name]))
             for name in forwards}  # fmt: skip
    times: dict[str, list[tuple[float, float]]] = {"ours": [], "reference": []}
    for _ in tqdm(range(args.pairs), desc="pairs", unit="pair"):
        for name in forwards:
            times[name].append(step(forwards[name], optimizers[name], precisions[name]))
    frames = args.batch * args.frames
    for name, values in times.items():
        wall = statistics.median(v[0] for v in values)
        cpu = statistics.median(v[1] for v in values)
        log.info("%-9s median step %.3f s wall → %.0f frames/s; %.3f CPU-s per step "
                 "(wall per step: %s)", name, wall, frames / wall, cpu,
                 ", ".join(f"{v[0]:.2f}" for v in values))  # fmt: skip
        log_fraction(name, flops[name], wall, precisions[name], peaks)
    ratios = [r[0] / o[0] for o, r in zip(times["ours"], times["reference"], strict=True)]
    cpu_ratios = [r[1] / o[1] for o, r in zip(times["ours"], times["reference"], strict=True)]
    log.info("speed-up ours / reference: median %.2f× wall (per pair: %s), %.2f× CPU time",
             statistics.median(ratios), ", ".join(f"{r:.2f}" for r in ratios),
             statistics.median(cpu_ratios))  # fmt: skip


if __name__ == "__main__":
    main()
