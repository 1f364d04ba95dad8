"""The motion VAE of MEVA: VAErec (given first frame) and VAErecV2 (predicted first frame).

One implementation, :class:`MotionVAE`, with the switch ``initial_frame``:

- ``"given"`` — VAErec (``vae_v1``): the decoder starts from the window's own first frame;
- ``"predicted"`` — VAErecV2 (``vae_v2``, the released model): an MLP (ReLU) and a linear layer
  predict the first "previous" frame from z, so decoding needs z only.

Architecture (MEVA_REFERENCE §1.3–1.4; the paper's sizes are the defaults): a bidirectional GRU
encoder (``encoder_hidden // 2`` per direction) over the window, mean-pooled over time, an MLP
(tanh after every layer), and two linear heads for μ and log σ². The decoder is a GRU cell fed
``[previous pose, z]`` at every step, fully autoregressive (its own output is the next input, no
teacher forcing), then an MLP (tanh) and a linear layer to the 144-d pose. At the paper's sizes
this is 5.11 M (VAErec) / 6.24 M (VAErecV2) parameters. (The original code sizes the decoder
input as ``pose + rnn hidden`` and the first-frame MLP input as the rnn hidden; both equal
``pose + latent`` / ``latent`` at the paper's sizes, which is what this class uses.)

Tensors are batch-major: a window is (B, T, 144), the 24 joints' 6D rotations (column layout,
``meva.geometry.rotations``) in SMPL-24 order, root first.

Optional levers (all off in the paper recipe; see ``docs/vae.md`` for what each does):

- ``delta_decoding``: each step outputs the change from the previous frame, x_t = x_{t−1} + Δ_t;
- ``normalize``: the encoder and decoder work on per-dimension standardised poses
  ((x − mean) / std, buffers set from training windows by :meth:`MotionVAE.set_normalization`);
  outputs are mapped back, so callers always see raw 6D;
- ``decoder_initial_hidden="latent"``: the decoder GRU starts from h_0 = tanh(W z + b) instead of
  zeros;
- ``decoder_time_periods``: the decoder input also gets sin/cos(2π t / period) of the step t.

Speed: the encoder's input projection is one matrix product for all frames and both
directions; both recurrences run in custom autograd functions that precompute the z part of the
decoder's input projection once per sequence, multiply by pre-transposed weights, and compute the
weight gradients as one large matrix product over all T·B rows after the backward time loop
(``tests/benchmarks/bench_vae.py`` measures the gain against the original's per-step style).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import torch
from torch import nn
from torch.autograd.function import FunctionCtx, once_differentiable

__all__ = ["INITIAL_FRAME_MODES", "MotionVAE", "VAEOutput"]

INITIAL_FRAME_MODES = ("given", "predicted")
InitialFrame = Literal["given", "predicted"]
INITIAL_HIDDEN_MODES = ("zeros", "latent")


# ----------------------------------------------------------------------------------------------
# GRU gate maths shared by both recurrences (gate order r, u(=z), n, as torch.nn.GRU).
# ----------------------------------------------------------------------------------------------
def _gru_gates(
    gi: torch.Tensor, gh: torch.Tensor, h: torch.Tensor, ru: torch.Tensor, n: torch.Tensor,
    h_new: torch.Tensor,
) -> None:  # fmt: skip
    """One GRU update into preallocated buffers: ru = σ(gi+gh)[r,u], n = tanh(gi_n + r·gh_n),
    h_new = n + u·(h − n). ``gi``/``gh`` (..., 3H) include their biases."""
    H = h.shape[-1]
    torch.add(gi[..., : 2 * H], gh[..., : 2 * H], out=ru)
    ru.sigmoid_()
    torch.addcmul(gi[..., 2 * H :], ru[..., :H], gh[..., 2 * H :], out=n)
    n.tanh_()
    torch.lerp(n, h, ru[..., H:], out=h_new)


def _gru_gates_backward(
    g: torch.Tensor, h: torch.Tensor, ru: torch.Tensor, n: torch.Tensor, ghn: torch.Tensor,
    g_gi: torch.Tensor, g_ghn: torch.Tensor,
) -> torch.Tensor:  # fmt: skip
    """Backward of :func:`_gru_gates` for the gradient ``g`` wrt h_new.

    Writes d/d(gi) into ``g_gi`` (..., 3H) and d/d(gh_n) into ``g_ghn`` (..., H); d/d(gh_r,u)
    equal d/d(gi_r,u). Returns the direct part of d/dh, g·u.
    """
    H = h.shape[-1]
    r, u = ru[..., :H], ru[..., H:]
    g_r, g_u, g_n = g_gi[..., :H], g_gi[..., H : 2 * H], g_gi[..., 2 * H :]
    g_direct = g * u
    torch.sub(g, g_direct, out=g_n)  # dL/dn = g·(1 − u)
    g_n.mul_(1.0 - n * n)  # through tanh
    torch.sub(h, n, out=g_u)
    g_u.mul_(g).mul_(u * (1.0 - u))  # g·(h − n)·σ'
    torch.mul(g_n, ghn, out=g_r)
    g_r.mul_(r * (1.0 - r))
    torch.mul(g_n, r, out=g_ghn)
    return g_direct


def _rows(x: torch.Tensor) -> torch.Tensor:
    """(..., F) → (rows, F) view for the batched weight-gradient products."""
    return x.reshape(-1, x.shape[-1])


class _GRUScan(torch.autograd.Function):
    """D independent GRU recurrences over time from precomputed input projections.

    gi (D, T, B, 3H) = W_ih x + b_ih per direction; w_hh (D, 3H, H); b_hh (D, 3H); h_0 = 0.
    Returns all hidden states (D, T, B, H).
    """

    @staticmethod
    def forward(
        ctx: FunctionCtx, gi: torch.Tensor, w_hh: torch.Tensor, b_hh: torch.Tensor
    ) -> torch.Tensor:
        D, T, B, _ = gi.shape
        H = w_hh.shape[-1]
        hs = gi.new_empty(T + 1, D, B, H)
        hs[0].zero_()
        gh_all = gi.new_empty(T, D, B, 3 * H)
        ru_all = gi.new_empty(T, D, B, 2 * H)
        n_all = gi.new_empty(T, D, B, H)
        w_hh_t = w_hh.transpose(1, 2).contiguous()
        bias = b_hh.unsqueeze(1)
        gi_t = gi.transpose(0, 1)  # (T, D, B, 3H)
        for t in range(T):
            torch.baddbmm(bias, hs[t], w_hh_t, out=gh_all[t])
            _gru_gates(gi_t[t], gh_all[t], hs[t], ru_all[t], n_all[t], hs[t + 1])
        ctx.save_for_backward(hs, gh_all, ru_all, n_all, w_hh)
        return hs[1:].transpose(0, 1)

    @staticmethod
    @once_differentiable
    def backward(ctx: FunctionCtx, g_out: torch.Tensor):
        hs, gh_all, ru_all, n_all, w_hh = ctx.saved_tensors
        T, D, B, H = n_all.shape
        g_out = g_out.transpose(0, 1)  # (T, D, B, H)
        g_gi = g_out.new_empty(T, D, B, 3 * H)
        g_ghn = g_out.new_empty(T, D, B, H)
        w_ru, w_n = w_hh[:, : 2 * H].contiguous(), w_hh[:, 2 * H :].contiguous()
        carry = torch.zeros_like(g_out[0])
        for t in range(T - 1, -1, -1):
            g = g_out[t] + carry
            direct = _gru_gates_backward(
                g, hs[t], ru_all[t], n_all[t], gh_all[t, ..., 2 * H :], g_gi[t], g_ghn[t]
            )
            carry = torch.baddbmm(direct, g_gi[t, ..., : 2 * H], w_ru)
            carry.baddbmm_(g_ghn[t], w_n)
        g_gh = torch.cat([g_gi[..., : 2 * H], g_ghn], dim=-1)  # (T, D, B, 3H)
        g_gh_d = g_gh.transpose(0, 1).reshape(D, T * B, 3 * H)
        h_prev = hs[:-1].transpose(0, 1).reshape(D, T * B, H)
        d_w_hh = torch.bmm(g_gh_d.transpose(1, 2), h_prev)
        d_b_hh = g_gh_d.sum(dim=1)
        return g_gi.transpose(0, 1), d_w_hh, d_b_hh


class _AutoregressiveDecode(torch.autograd.Function):
    """The decoder loop: GRU cell on [x_{t−1}, z] → MLP (tanh) → linear → x_t, for T steps.

    Inputs: x0 (B, P) the first previous pose; z_proj (B, 3H) = W_ih[:, P:] z + b_ih, computed
    once per sequence (or (T, B, 3H) when the input also has per-step features); h0 (B, H) the
    initial hidden state; w_x (3H, P) = W_ih[:, :P];
    w_hh (3H, H); b_hh (3H,); out_w (P, K); out_b (P,); ``steps``; ``delta`` (x_t = x_{t−1} +
    out); then the MLP's (weight, bias) pairs.
    Returns the poses (T, B, P).
    """

    @staticmethod
    def forward(
        ctx: FunctionCtx, x0: torch.Tensor, z_proj: torch.Tensor, h0: torch.Tensor,
        w_x: torch.Tensor, w_hh: torch.Tensor, b_hh: torch.Tensor, out_w: torch.Tensor,
        out_b: torch.Tensor, steps: int, delta: bool, *mlp: torch.Tensor,
    ) -> torch.Tensor:  # fmt: skip
        B, P = x0.shape
        H = w_hh.shape[1]
        weights, biases = mlp[0::2], mlp[1::2]
        hs = x0.new_empty(steps + 1, B, H)
        hs[0] = h0
        gh_all = x0.new_empty(steps, B, 3 * H)
        ru_all = x0.new_empty(steps, B, 2 * H)
        n_all = x0.new_empty(steps, B, H)
        acts = [x0.new_empty(steps, B, w.shape[0]) for w in weights]
        ys = x0.new_empty(steps, B, P)
        gi = x0.new_empty(B, 3 * H)
        w_x_t, w_hh_t, out_w_t = (w.t().contiguous() for w in (w_x, w_hh, out_w))
        weights_t = [w.t().contiguous() for w in weights]
        x = x0
        for t in range(steps):
            torch.addmm(z_proj if z_proj.dim() == 2 else z_proj[t], x, w_x_t, out=gi)
            torch.addmm(b_hh, hs[t], w_hh_t, out=gh_all[t])
            _gru_gates(gi, gh_all[t], hs[t], ru_all[t], n_all[t], hs[t + 1])
            a = hs[t + 1]
            for k, (w_t, b) in enumerate(zip(weights_t, biases, strict=True)):
                torch.addmm(b, a, w_t, out=acts[k][t])
                a = acts[k][t].tanh_()
            torch.addmm(out_b, a, out_w_t, out=ys[t])
            if delta:
                ys[t].add_(x)
            x = ys[t]
        ctx.save_for_backward(x0, ys, hs, gh_all, ru_all, n_all, w_x, w_hh, out_w, *weights, *acts)
        ctx.delta = delta
        ctx.per_step_input = z_proj.dim() == 3
        ctx.num_layers = len(weights)
        return ys

    @staticmethod
    @once_differentiable
    def backward(ctx: FunctionCtx, g_ys: torch.Tensor):
        x0, ys, hs, gh_all, ru_all, n_all, w_x, w_hh, out_w, *rest = ctx.saved_tensors
        L = ctx.num_layers
        weights, acts = rest[:L], rest[L:]
        T, B, _ = ys.shape
        H = w_hh.shape[1]
        w_x = w_x.contiguous()
        w_ru, w_n = w_hh[: 2 * H], w_hh[2 * H :]
        g_y_all = torch.empty_like(ys)
        g_pre = [torch.empty_like(a) for a in acts]
        g_gi = ys.new_empty(T, B, 3 * H)
        g_ghn = ys.new_empty(T, B, H)
        g_x = torch.zeros_like(x0)
        carry = ys.new_zeros(B, H)
        for t in range(T - 1, -1, -1):
            g_y = torch.add(g_ys[t], g_x, out=g_y_all[t])
            g = g_y @ out_w
            for k in range(L - 1, -1, -1):
                a = acts[k][t]
                torch.mul(g, 1.0 - a * a, out=g_pre[k][t])
                g = g_pre[k][t] @ weights[k]
            g.add_(carry)
            direct = _gru_gates_backward(
                g, hs[t], ru_all[t], n_all[t], gh_all[t, :, 2 * H :], g_gi[t], g_ghn[t]
            )
            carry = torch.addmm(direct, g_gi[t, :, : 2 * H], w_ru)
            carry.addmm_(g_ghn[t], w_n)
            g_x = g_gi[t] @ w_x
            if ctx.delta:
                g_x.add_(g_y)
        layer_inputs = [hs[1:], *acts]
        d_out_w = _rows(g_y_all).t() @ _rows(layer_inputs[-1])
        d_out_b = _rows(g_y_all).sum(0)
        d_mlp: list[torch.Tensor] = []
        for k in range(L):
            d_mlp += [_rows(g_pre[k]).t() @ _rows(layer_inputs[k]), _rows(g_pre[k]).sum(0)]
        g_gh = torch.cat([g_gi[..., : 2 * H], g_ghn], dim=-1)
        d_w_hh = _rows(g_gh).t() @ _rows(hs[:-1])
        d_b_hh = _rows(g_gh).sum(0)
        x_prev = torch.cat([x0.unsqueeze(0), ys[:-1]], dim=0)
        d_w_x = _rows(g_gi).t() @ _rows(x_prev)
        d_z_proj = g_gi if ctx.per_step_input else g_gi.sum(0)
        return g_x, d_z_proj, carry, d_w_x, d_w_hh, d_b_hh, d_out_w, d_out_b, None, None, *d_mlp


# ----------------------------------------------------------------------------------------------
# The model.
# ----------------------------------------------------------------------------------------------
def _mlp(in_dim: int, hidden: tuple[int, ...], activation: type[nn.Module]) -> nn.Sequential:
    """Linear layers with ``activation`` after each one, the last included (DLow's MLP)."""
    layers: list[nn.Module] = []
    for width in hidden:
        layers += [nn.Linear(in_dim, width), activation()]
        in_dim = width
    return nn.Sequential(*layers)


def _check_size(name: str, value: object, *, even: bool = False) -> int:
    if not isinstance(value, int) or isinstance(value, bool) or value < 1:
        raise ValueError(f"{name}: expected a positive integer, got {value!r}")
    if even and value % 2:
        raise ValueError(f"{name}: expected an even size (split over two directions), got {value}")
    return value


@dataclass(frozen=True)
class VAEOutput:
    """What :meth:`MotionVAE.forward` returns: ``recon`` (B, T, P) raw 6D, ``mu`` and
    ``logvar`` (B, latent_dim), ``z`` (B, latent_dim) the code that was decoded, and
    ``initial`` (B, P) raw 6D, the decoder's first "previous" frame (given or predicted)."""

    recon: torch.Tensor
    mu: torch.Tensor
    logvar: torch.Tensor
    z: torch.Tensor
    initial: torch.Tensor | None = None


class MotionVAE(nn.Module):
    """VAErec / VAErecV2 (``initial_frame`` = ``"given"`` / ``"predicted"``); see the module doc.

    Args:
        pose_dim: P, the per-frame size (144 = 24 joints × 6D).
        window: W, the training window length; :meth:`decode` runs W steps unless told otherwise.
        latent_dim: size of z (512 in the paper).
        encoder_hidden: bidirectional GRU output size (512 = 256 per direction).
        decoder_hidden: decoder GRU cell size (512).
        mlp_hidden: hidden sizes of the encoder and decoder MLPs ((1024, 512)).
        init_mlp_hidden: hidden sizes of VAErecV2's first-frame MLP ((1024, 512)); unused for
            ``"given"``.
        initial_frame: ``"given"`` (VAErec) or ``"predicted"`` (VAErecV2).
        delta_decoding: decode frame-to-frame changes instead of poses (a quickstart lever).
        normalize: work on per-dimension standardised poses (a quickstart lever).
        decoder_initial_hidden: ``"zeros"`` (the original) or ``"latent"``: h_0 = tanh(W z + b),
            so the decoder does not spend its first steps warming up (a quickstart lever).
        decoder_time_periods: periods (frames) of sin/cos features of the step index added to
            the decoder input, an oscillator basis for periodic motion (a lever; () = off).
    """

    def __init__(
        self,
        pose_dim: int = 144,
        window: int = 90,
        latent_dim: int = 512,
        encoder_hidden: int = 512,
        decoder_hidden: int = 512,
        mlp_hidden: tuple[int, ...] | list[int] = (1024, 512),
        init_mlp_hidden: tuple[int, ...] | list[int] = (1024, 512),
        initial_frame: InitialFrame = "predicted",
        delta_decoding: bool = False,
        normalize: bool = False,
        decoder_initial_hidden: Literal["zeros", "latent"] = "zeros",
        decoder_time_periods: tuple[float, ...] | list[float] = (),
    ) -> None:
        super().__init__()
        if initial_frame not in INITIAL_FRAME_MODES:
            raise ValueError(
                f"initial_frame: expected one of {INITIAL_FRAME_MODES}, got {initial_frame!r}"
            )
        if decoder_initial_hidden not in INITIAL_HIDDEN_MODES:
            raise ValueError(
                f"decoder_initial_hidden: expected one of {INITIAL_HIDDEN_MODES}, "
                f"got {decoder_initial_hidden!r}"
            )
        mlp_hidden = tuple(_check_size("mlp_hidden[]", w) for w in mlp_hidden)
        init_mlp_hidden = tuple(_check_size("init_mlp_hidden[]", w) for w in init_mlp_hidden)
        if not mlp_hidden:
            raise ValueError("mlp_hidden: expected at least one hidden size, got []")
        self.pose_dim = _check_size("pose_dim", pose_dim)
        self.window = _check_size("window", window)
        self.latent_dim = _check_size("latent_dim", latent_dim)
        self.initial_frame = initial_frame
        self.delta_decoding = bool(delta_decoding)
        self.normalize = bool(normalize)
        self.decoder_initial_hidden = decoder_initial_hidden
        self.decoder_time_periods = tuple(float(p) for p in decoder_time_periods)
        if any(not p > 0 for p in self.decoder_time_periods):
            raise ValueError(
                f"decoder_time_periods: expected positive periods in frames, got "
                f"{list(decoder_time_periods)}"
            )
        enc = _check_size("encoder_hidden", encoder_hidden, even=True)
        dec = _check_size("decoder_hidden", decoder_hidden)

        self.encoder_rnn = nn.GRU(pose_dim, enc // 2, bidirectional=True)
        self.encoder_mlp = _mlp(enc, mlp_hidden, nn.Tanh)
        self.mu_head = nn.Linear(mlp_hidden[-1], latent_dim)
        self.logvar_head = nn.Linear(mlp_hidden[-1], latent_dim)
        time_dim = 2 * len(self.decoder_time_periods)
        self.decoder_cell = nn.GRUCell(pose_dim + latent_dim + time_dim, dec)
        self.decoder_mlp = _mlp(dec, mlp_hidden, nn.Tanh)
        self.decoder_out = nn.Linear(mlp_hidden[-1], pose_dim)
        if decoder_initial_hidden == "latent":
            self.decoder_init_hidden = nn.Linear(latent_dim, dec)
        if initial_frame == "predicted":
            if not init_mlp_hidden:
                raise ValueError("init_mlp_hidden: expected at least one hidden size, got []")
            self.init_pose_mlp = _mlp(latent_dim, init_mlp_hidden, nn.ReLU)
            self.init_pose_out = nn.Linear(init_mlp_hidden[-1], pose_dim)
        self.register_buffer("pose_mean", torch.zeros(pose_dim))
        self.register_buffer("pose_std", torch.ones(pose_dim))

    # -- normalisation ------------------------------------------------------------------------
    def set_normalization(self, mean: torch.Tensor, std: torch.Tensor) -> None:
        """Set the per-dimension statistics (P,) used when ``normalize`` is on (std > 0)."""
        mean = torch.as_tensor(mean, dtype=self.pose_mean.dtype)
        std = torch.as_tensor(std, dtype=self.pose_std.dtype)
        if mean.shape != (self.pose_dim,) or std.shape != (self.pose_dim,):
            raise ValueError(
                f"set_normalization: expected mean and std of shape ({self.pose_dim},), "
                f"got {tuple(mean.shape)} and {tuple(std.shape)}"
            )
        if not (torch.isfinite(mean).all() and torch.isfinite(std).all() and (std > 0).all()):
            raise ValueError("set_normalization: mean must be finite and std finite and > 0")
        self.pose_mean.copy_(mean)
        self.pose_std.copy_(std)

    def to_model_space(self, x: torch.Tensor) -> torch.Tensor:
        """Raw 6D (..., P) → the space the networks work in (standardised when ``normalize``)."""
        return (x - self.pose_mean) / self.pose_std if self.normalize else x

    def from_model_space(self, x: torch.Tensor) -> torch.Tensor:
        """Inverse of :meth:`to_model_space`."""
        return x * self.pose_std + self.pose_mean if self.normalize else x

    # -- encoder / decoder --------------------------------------------------------------------
    def _check_window(self, x: torch.Tensor, name: str) -> None:
        if not isinstance(x, torch.Tensor) or x.dim() != 3 or x.shape[-1] != self.pose_dim:
            got = tuple(x.shape) if isinstance(x, torch.Tensor) else type(x).__name__
            raise ValueError(f"{name}: expected a (B, T, {self.pose_dim}) tensor, got {got}")
        if x.shape[1] < 1:
            raise ValueError(f"{name}: expected at least one frame, got shape {tuple(x.shape)}")

    def encode(self, x: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """Windows (B, T, P) raw 6D → (μ, log σ²), each (B, latent_dim)."""
        self._check_window(x, "x")
        xm = self.to_model_space(x).transpose(0, 1)  # (T, B, P)
        rnn = self.encoder_rnn
        H = rnn.hidden_size
        w_ih = torch.cat([rnn.weight_ih_l0, rnn.weight_ih_l0_reverse], dim=0)
        b_ih = torch.cat([rnn.bias_ih_l0, rnn.bias_ih_l0_reverse], dim=0)
        gi = torch.nn.functional.linear(xm, w_ih, b_ih)  # (T, B, 6H): all frames, both directions
        gi = torch.stack([gi[..., : 3 * H], gi[..., 3 * H :].flip(0)], dim=0)
        w_hh = torch.stack([rnn.weight_hh_l0, rnn.weight_hh_l0_reverse], dim=0)
        b_hh = torch.stack([rnn.bias_hh_l0, rnn.bias_hh_l0_reverse], dim=0)
        hs = _GRUScan.apply(gi, w_hh, b_hh)  # (2, T, B, H); direction 1 in reversed time
        pooled = torch.cat([hs[0].mean(0), hs[1].mean(0)], dim=-1)  # time order is irrelevant
        h = self.encoder_mlp(pooled)
        return self.mu_head(h), self.logvar_head(h)

    def reparameterize(self, mu: torch.Tensor, logvar: torch.Tensor) -> torch.Tensor:
        """z = μ + ε·exp(½ log σ²) in training mode, z = μ in eval mode."""
        if not self.training:
            return mu
        return mu + torch.randn_like(mu) * torch.exp(0.5 * logvar)

    def decode(
        self, z: torch.Tensor, steps: int | None = None, first_frame: torch.Tensor | None = None
    ) -> torch.Tensor:
        """z (B, latent_dim) → poses (B, steps, P) raw 6D (``steps`` defaults to ``window``).

        ``first_frame`` (B, P) raw 6D is required for ``"given"`` (VAErec; the first output is
        predicted from it, as the original) and must be None for ``"predicted"``.
        """
        return self._decode(z, steps, self._initial_frame(z, first_frame))[0]

    def time_features(self, steps: int, like: torch.Tensor) -> torch.Tensor:
        """(steps, 2K) [sin, cos](2π t / period) for each of ``decoder_time_periods`` (frames)."""
        t = torch.arange(steps, dtype=like.dtype, device=like.device).unsqueeze(1)
        periods = torch.as_tensor(self.decoder_time_periods, dtype=like.dtype, device=like.device)
        angle = 2.0 * torch.pi * t / periods
        return torch.cat([torch.sin(angle), torch.cos(angle)], dim=1)

    def _initial_frame(self, z: torch.Tensor, first_frame: torch.Tensor | None) -> torch.Tensor:
        """The decoder's first "previous" frame (B, P) in model space: given or predicted."""
        if z.dim() != 2 or z.shape[-1] != self.latent_dim:
            raise ValueError(f"z: expected (B, {self.latent_dim}), got {tuple(z.shape)}")
        if self.initial_frame == "given":
            if first_frame is None or first_frame.shape != (z.shape[0], self.pose_dim):
                got = None if first_frame is None else tuple(first_frame.shape)
                raise ValueError(
                    f"first_frame: VAErec (initial_frame='given') needs a ({z.shape[0]}, "
                    f"{self.pose_dim}) first frame, got {got}"
                )
            return self.to_model_space(first_frame)
        if first_frame is not None:
            raise ValueError(
                "first_frame: VAErecV2 (initial_frame='predicted') predicts its first frame "
                "from z; pass first_frame=None"
            )
        return self.init_pose_out(self.init_pose_mlp(z))

    def _decode(
        self, z: torch.Tensor, steps: int | None, x0: torch.Tensor
    ) -> tuple[torch.Tensor, torch.Tensor]:
        """Poses (B, steps, P) and the initial frame (B, P), both raw 6D, from model-space x0."""
        steps = self.window if steps is None else _check_size("steps", steps)
        cell = self.decoder_cell
        P = self.pose_dim
        L = self.latent_dim
        z_proj = torch.addmm(cell.bias_ih, z, cell.weight_ih[:, P : P + L].t())
        if self.decoder_time_periods:
            time_proj = self.time_features(steps, z) @ cell.weight_ih[:, P + L :].t()  # (T, 3H)
            z_proj = z_proj.unsqueeze(0) + time_proj.unsqueeze(1)
        mlp = [p for layer in self.decoder_mlp if isinstance(layer, nn.Linear) for p in
               (layer.weight, layer.bias)]  # fmt: skip
        if self.decoder_initial_hidden == "latent":
            h0 = torch.tanh(self.decoder_init_hidden(z))
        else:
            h0 = z.new_zeros(z.shape[0], cell.hidden_size)
        ys = _AutoregressiveDecode.apply(
            x0, z_proj, h0, cell.weight_ih[:, :P], cell.weight_hh, cell.bias_hh,
            self.decoder_out.weight, self.decoder_out.bias, steps, self.delta_decoding, *mlp,
        )  # fmt: skip
        return self.from_model_space(ys.transpose(0, 1)), self.from_model_space(x0)

    def forward(self, x: torch.Tensor) -> VAEOutput:
        """Encode windows (B, T, P), sample z (μ in eval mode), decode T frames."""
        mu, logvar = self.encode(x)
        z = self.reparameterize(mu, logvar)
        first = x[:, 0] if self.initial_frame == "given" else None
        recon, initial = self._decode(z, x.shape[1], self._initial_frame(z, first))
        return VAEOutput(recon=recon, mu=mu, logvar=logvar, z=z, initial=initial)
