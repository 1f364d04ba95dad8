"""Training throughput of the motion VAE against a reference written as the original is.

    python tests/benchmarks/bench_vae.py [--pairs 20] [--batch 32] [--window 90]
                                         [--precision auto|fp32|bf16-mixed]

Both models are VAErecV2 at the paper's sizes (6.24 M parameters) and run the same training step:
forward, the reference loss (summed squared error / B + 20 × root-6D + 0.1 × KLD), backward,
gradient-norm clip 5 and an Adam step. The reference steps ``nn.GRUCell``s by hand for both
encoder directions and the decoder (concatenating [x_prev, z] at every step, no precomputation),
as MEVA's DLow-derived RNN does, and uses torch's default Adam, as the original. Ours uses the
optimiser our training uses (``VAELitModule.configure_optimizers``: the same Adam update with
torch's fused kernel, ``meva.training.optim.adam_optimizer``). Single steps alternate
between the two so that load from other processes hits both alike; the script reports each
one's windows/s (from its median step time) and the median of the per-pair speed-ups
(ours / reference). The machine is shared, so the process's CPU time per step is reported too
(with more than one thread it includes the threads' busy waiting).

Ours runs at ``--precision`` (``auto``: bf16-mixed where the CPU has native bf16, as training
does; autocast around forward and loss, as Lightning's ``bf16-mixed``); the reference stays fp32.
Both throughputs are also given as a fraction of the machine's GEMM peak measured in the same
run (``machine_peak.py``: fp32 for the reference, the precision's own for ours).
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
from torch import nn  # noqa: E402
from tqdm import tqdm  # noqa: E402

from meva.models.vae import MotionVAE  # noqa: E402
from meva.precision import PRECISIONS, inference_precision, resolve_precision  # noqa: E402
from meva.training.optim import adam_optimizer  # noqa: E402

log = logging.getLogger("bench_vae")


class ReferenceVAErecV2(nn.Module):
    """VAErecV2 written in the original's style: per-step GRUCell loops everywhere."""

    def __init__(self, pose_dim: int = 144, latent: int = 512, rnn: int = 512) -> None:
        super().__init__()

        def mlp(i: int, act: type[nn.Module]) -> nn.Sequential:
            return nn.Sequential(nn.Linear(i, 1024), act(), nn.Linear(1024, 512), act())

        self.enc_fwd = nn.GRUCell(pose_dim, rnn // 2)
        self.enc_bwd = nn.GRUCell(pose_dim, rnn // 2)
        self.enc_mlp = mlp(rnn, nn.Tanh)
        self.mu, self.logvar = nn.Linear(512, latent), nn.Linear(512, latent)
        self.dec_cell = nn.GRUCell(pose_dim + latent, rnn)
        self.dec_mlp = mlp(rnn, nn.Tanh)
        self.dec_out = nn.Linear(512, pose_dim)
        self.init_mlp = mlp(latent, nn.ReLU)
        self.init_out = nn.Linear(512, pose_dim)

    def forward(self, x: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        x = x.transpose(0, 1)  # (T, B, P), time-major as the original
        T, B, _ = x.shape
        h_f = x.new_zeros(B, self.enc_fwd.hidden_size)
        h_b = x.new_zeros(B, self.enc_bwd.hidden_size)
        out_f, out_b = [], []
        for t in range(T):
            h_f = self.enc_fwd(x[t], h_f)
            out_f.append(h_f)
        for t in reversed(range(T)):
            h_b = self.enc_bwd(x[t], h_b)
            out_b.append(h_b)
        enc = torch.cat([torch.stack(out_f), torch.stack(out_b[::-1])], dim=-1)
        h = self.enc_mlp(enc.mean(0))
        mu, logvar = self.mu(h), self.logvar(h)
        z = mu + torch.randn_like(mu) * torch.exp(0.5 * logvar)
        prev = self.init_out(self.init_mlp(z))
        h_d = x.new_zeros(B, self.dec_cell.hidden_size)
        frames = []
        for _ in range(T):
            h_d = self.dec_cell(torch.cat([prev, z], dim=1), h_d)
            prev = self.dec_out(self.dec_mlp(h_d))
            frames.append(prev)
        return torch.stack(frames).transpose(0, 1), mu, logvar


def _loss(recon: torch.Tensor, x: torch.Tensor, mu: torch.Tensor, lv: torch.Tensor) -> torch.Tensor:
    B = x.shape[0]
    sq = (recon - x).pow(2)
    kld = -0.5 * (1 + lv - mu.pow(2) - lv.exp()).sum() / B
    return sq.sum() / B + 20.0 * sq[..., :6].sum() / B + 0.1 * kld


def _forward_backward(model: nn.Module, x: torch.Tensor, precision: str) -> None:
    """Forward and loss at ``precision`` (autocast, as Lightning's bf16-mixed), backward."""
    with inference_precision(precision):
        out = model(x)
        recon, mu, lv = (out.recon, out.mu, out.logvar) if hasattr(out, "recon") else out
        loss = _loss(recon.float(), x, mu.float(), lv.float())
    loss.backward()


def _train_step(
    model: nn.Module, opt: torch.optim.Optimizer, x: torch.Tensor, precision: str = "fp32"
) -> tuple[float, float]:
    """One timed training step (forward, loss, backward, clip, Adam); returns (wall, CPU) s."""
    start, cpu = time.perf_counter(), time.process_time()
    opt.zero_grad(set_to_none=True)
    _forward_backward(model, x, precision)
    torch.nn.utils.clip_grad_norm_(model.parameters(), 5.0)
    opt.step()
    return time.perf_counter() - start, time.process_time() - cpu


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--pairs", type=int, default=20, help="alternating step pairs timed")
    parser.add_argument("--batch", type=int, default=32)
    parser.add_argument("--window", type=int, default=90)
    parser.add_argument("--precision", choices=PRECISIONS, default="auto", help="ours only")
    args = parser.parse_args()
    if args.pairs < 2:
        parser.error(f"--pairs: at least 2 (the per-pair ratios' quartiles), got {args.pairs}")
    logging.basicConfig(level=logging.INFO, format="%(message)s")
    precision = resolve_precision(args.precision)
    peaks = measure_peaks()

    torch.manual_seed(0)
    ours = MotionVAE(window=args.window, initial_frame="predicted")
    reference = ReferenceVAErecV2()
    n_ours = sum(p.numel() for p in ours.parameters())
    n_ref = sum(p.numel() for p in reference.parameters())
    if n_ours != n_ref:
        raise RuntimeError(f"parameter counts differ: ours {n_ours}, reference {n_ref}")
    x = torch.randn(args.batch, args.window, 144)
    log.info(
        "VAErecV2, %d parameters, batch %d, W = %d, %d torch threads; ours at %s",
        n_ours, args.batch, args.window, torch.get_num_threads(), precision,
    )  # fmt: skip
    opt_ours = adam_optimizer(list(ours.parameters()), lr=1e-4, weight_decay=0.0)
    opt_ref = torch.optim.Adam(reference.parameters(), lr=1e-4)
    for _ in range(2):  # warm-up: allocations, Adam state
        _train_step(ours, opt_ours, x, precision), _train_step(reference, opt_ref, x)
    flops = {"reference": count_flops(lambda: _forward_backward(reference, x, "fp32")),
             "ours": count_flops(lambda: _forward_backward(ours, x, precision))}  # fmt: skip
    # Alternate single steps so that load from other processes falls on both alike.
    ref_steps, our_steps = [], []
    for _ in tqdm(range(args.pairs), desc="step pairs"):
        ref_steps.append(_train_step(reference, opt_ref, x))
        our_steps.append(_train_step(ours, opt_ours, x, precision))
    (ref_times, ref_cpu), (our_times, our_cpu) = (
        zip(*s, strict=True) for s in (ref_steps, our_steps)
    )
    ratios = [r / o for r, o in zip(ref_times, our_times, strict=True)]
    ref_wps = args.batch / statistics.median(ref_times)
    our_wps = args.batch / statistics.median(our_times)
    for name, wps, wall, cpu in (
        ("reference", ref_wps, ref_times, ref_cpu), ("ours     ", our_wps, our_times, our_cpu)
    ):  # fmt: skip
        log.info(
            "%s: %.1f windows/s (median step %.3f s, %.3f CPU-s)",
            name, wps, statistics.median(wall), statistics.median(cpu),
        )  # fmt: skip
    log_fraction("reference", flops["reference"], statistics.median(ref_times), "fp32", peaks)
    log_fraction("ours", flops["ours"], statistics.median(our_times), precision, peaks)
    q = statistics.quantiles(ratios, n=4)
    log.info(
        "speed-up ours/reference: median of per-pair ratios %.2f (quartiles %.2f-%.2f), "
        "ratio of median throughputs %.2f, of median CPU times %.2f, %d pairs",
        statistics.median(ratios), q[0], q[2], our_wps / ref_wps,
        statistics.median(ref_cpu) / statistics.median(our_cpu), len(ratios),
    )  # fmt: skip


if __name__ == "__main__":
    main()
