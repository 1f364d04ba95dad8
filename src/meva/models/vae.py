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

Speed: both recurrences run in custom autograd functions. The encoder's input projection is one
matrix product per direction over all frames, done inside its function; the z part of the
decoder's input projection is computed once per sequence. Each step's gates live in one buffer
that the input and hidden products (pre-transposed weights) accumulate into, biases added once
before the loop; the gate maths then runs in place, and the backward uses fused kernels
(tanh/sigmoid backward), one hidden-state product per step and preallocated per-step views.
Every weight gradient is one large product over all T·B rows after the backward time loop
(layout: the comment above ``_Cols``; ``tests/benchmarks/bench_vae.py`` measures the gain
against the original's per-step style).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Literal, NamedTuple

import torch
from torch import nn
from torch.autograd.function import FunctionCtx, once_differentiable

from meva.checks import checked_int
from meva.precision import autocast_dtype, full_precision

__all__ = ["INITIAL_FRAME_MODES", "MotionVAE", "VAEOutput"]

INITIAL_FRAME_MODES = ("given", "predicted")
InitialFrame = Literal["given", "predicted"]
INITIAL_HIDDEN_MODES = ("zeros", "latent")


# ----------------------------------------------------------------------------------------------
# GRU gate maths shared by both recurrences (gate order r, u(=z), n, as torch.nn.GRU).
#
# A step's gates live in one (..., 4H) buffer with the columns [i_n | r | u | h_n]:
# i_n = W_in x + b_in; r, u = W_i{r,u} x + W_h{r,u} h + b_i{r,u} + b_h{r,u} (the input and the
# hidden product accumulate into the same columns, so both biases go in once, before the loop);
# h_n = W_hn h + b_hn, kept apart because n = tanh(i_n + r ⊙ h_n). The input product adds into
# columns [0, 3H) (its weight's rows rolled to the order n, r, u), the hidden product into
# columns [H, 4H) (torch's own order r, u, n): no step copies a bias. The step then works in
# place, leaving [n | r | u | h_n] (σ over r, u; n over i_n), which is all its backward needs.
# The gradient buffers have the same layout (d/d(i_n), d/d(r, u) before σ, d/d(h_n)), so the
# backward's hidden-state product and each weight gradient are one product over a contiguous
# column range, with no concatenation.
# ----------------------------------------------------------------------------------------------
_tanh_backward = torch.ops.aten.tanh_backward.grad_input  # g·(1 − y²), one kernel
_sigmoid_backward = torch.ops.aten.sigmoid_backward.grad_input  # g·y·(1 − y), one kernel


class _Cols(NamedTuple):
    """Per-step views (tuples over time) of a gate or gradient buffer's column ranges."""

    x: tuple[torch.Tensor, ...]  # [0, 3H): where the input product goes
    h: tuple[torch.Tensor, ...]  # [H, 4H): where the hidden product goes
    n: tuple[torch.Tensor, ...]  # [0, H)
    ru: tuple[torch.Tensor, ...]  # [H, 3H)
    r: tuple[torch.Tensor, ...]  # [H, 2H)
    u: tuple[torch.Tensor, ...]  # [2H, 3H)
    hn: tuple[torch.Tensor, ...]  # [3H, 4H)


def _cols(buf: torch.Tensor, dim: int) -> _Cols:
    """:class:`_Cols` of ``buf`` (..., 4H), split along its time dimension ``dim`` (one call
    per range, instead of indexing inside the loop)."""
    H = buf.shape[-1] // 4
    spans = ((0, 3), (1, 4), (0, 1), (1, 3), (1, 2), (2, 3), (3, 4))
    return _Cols(*(buf[..., a * H : b * H].unbind(dim) for a, b in spans))


def _gate_bias(gi: torch.Tensor, b_hh: torch.Tensor) -> torch.Tensor:
    """The buffer's starting value (..., 4H) [i_n | r | u | h_n] from the input part ``gi``
    (..., 3H) (b_ih, or the decoder's z projection) and b_hh (..., 3H), both in (r, u, n)."""
    H = b_hh.shape[-1] // 3
    hn = b_hh[..., 2 * H :].expand_as(gi[..., 2 * H :])
    return torch.cat([gi[..., 2 * H :], gi[..., : 2 * H] + b_hh[..., : 2 * H], hn], dim=-1)


def _gru_step(q: _Cols, t: int, h: torch.Tensor, h_new: torch.Tensor) -> None:
    """Step t's GRU update, in place on its summed pre-activations: [r, u] = σ(·),
    n = tanh(i_n + r ⊙ h_n) (over i_n), then h_new = n + u ⊙ (h − n)."""
    q.ru[t].sigmoid_()
    n = q.n[t].addcmul_(q.r[t], q.hn[t]).tanh_()
    torch.lerp(n, h, q.u[t], out=h_new)


def _gru_step_backward(g: torch.Tensor, h: torch.Tensor, q: _Cols, gq: _Cols, t: int) -> None:
    """Backward of :func:`_gru_step` for the gradient ``g`` wrt h_new, into step t of the
    gradient buffer ``gq``. The direct part of d/dh, g ⊙ u, is left to the caller (it joins
    the hidden-state product)."""
    n, u = q.n[t], q.u[t]
    g_n = torch.addcmul(g, g, u, value=-1.0, out=gq.n[t])  # d/dn = g ⊙ (1 − u)
    _tanh_backward(g_n, n, grad_input=g_n)  # d/d(i_n)
    torch.mul(g_n, q.hn[t], out=gq.r[t])
    torch.sub(h, n, out=gq.u[t]).mul_(g)
    _sigmoid_backward(gq.ru[t], q.ru[t], grad_input=gq.ru[t])  # d/d(r, u before σ)
    torch.mul(g_n, q.r[t], out=gq.hn[t])  # d/d(h_n)


def _rows(x: torch.Tensor) -> torch.Tensor:
    """(..., F) → (rows, F) view for the batched weight-gradient products."""
    return x.reshape(-1, x.shape[-1])


# ----------------------------------------------------------------------------------------------
# Products under mixed precision. ``low`` is the operand dtype of the matrix products (bf16
# under autocast, captured when a function's forward starts and kept for its backward) or None
# (fp32 throughout). Buffers, recurrent states and every accumulation stay fp32: a product with
# ``low`` operands is added into its fp32 buffer. The right operand ``b`` of a per-step product
# is cast once, before the loop (:func:`_operand`).
# ----------------------------------------------------------------------------------------------
def _low_dtype(x: torch.Tensor) -> torch.dtype | None:
    """The products' operand dtype for a forward started now: autocast's, else None."""
    return autocast_dtype(x.device.type)


def _accumulator(x: torch.Tensor, low: torch.dtype | None) -> torch.Tensor:
    """``x`` in fp32 under mixed precision (an autocast output may be bf16), else as it is."""
    return x if low is None else x.float()


def _operand(b: torch.Tensor, low: torch.dtype | None) -> torch.Tensor:
    """``b`` as a product operand: itself, or a copy in ``low`` when given."""
    return b if low is None else b.to(low)


def _add_product(
    out: torch.Tensor, a: torch.Tensor, b: torch.Tensor, low: torch.dtype | None
) -> torch.Tensor:
    """``out += a @ b`` in place (2-D, or batched 3-D); ``b`` already an :func:`_operand`."""
    if low is None:
        return out.baddbmm_(a, b) if out.dim() == 3 else out.addmm_(a, b)
    return out.add_(torch.matmul(a.to(low), b))


def _product(a: torch.Tensor, b: torch.Tensor, low: torch.dtype | None) -> torch.Tensor:
    """``a @ b`` in fp32 (2-D or batched), from ``low`` operands when given."""
    if low is None:
        return torch.matmul(a, b)
    return torch.matmul(a.to(low), b.to(low)).float()


def _scan(q: torch.Tensor, w_hh: torch.Tensor, low: torch.dtype | None) -> torch.Tensor:
    """D independent GRU recurrences (h_0 = 0) over the gate buffer q (D, T, B, 4H), whose
    input part is filled in; completes q in place. Returns the hidden states (D, T + 1, B, H),
    h_0 first."""
    D, T, B, _ = q.shape
    hs = q.new_empty(D, T + 1, B, w_hh.shape[-1])
    hs[:, 0].zero_()
    w_hh_t = _operand(w_hh.transpose(1, 2).contiguous(), low)
    h, qc = hs.unbind(1), _cols(q, 1)
    for t in range(T):
        _add_product(qc.h[t], h[t], w_hh_t, low)
        _gru_step(qc, t, h[t], h[t + 1])
    return hs


def _scan_backward(
    g_out: torch.Tensor, hs: torch.Tensor, q: torch.Tensor, w_hh: torch.Tensor,
    low: torch.dtype | None,
) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:  # fmt: skip
    """Backward of :func:`_scan` for the gradient g_out (D, T, B, H) wrt hs[:, 1:]. Returns the
    gradient buffer (D, T, B, 4H), d_w_hh (D, 3H, H) and d_b_hh (D, 3H)."""
    D, T, B, _ = q.shape
    H = w_hh.shape[-1]
    g_buf = q.new_empty(D, T, B, 4 * H)
    g_out = _accumulator(g_out, low)
    g_step, h, qc, gc = g_out.unbind(1), hs.unbind(1), _cols(q, 1), _cols(g_buf, 1)
    w_hh_b = _operand(w_hh, low)
    g = g_step[T - 1]
    for t in range(T - 1, -1, -1):
        _gru_step_backward(g, h[t], qc, gc, t)
        if t:  # h_0 = 0 is a constant: no gradient past the first step
            g = _add_product(torch.addcmul(g_step[t - 1], g, qc.u[t]), gc.h[t], w_hh_b, low)
    g_rows = g_buf.view(D, T * B, 4 * H)
    d_w_hh = _product(g_rows[..., H:].transpose(1, 2), hs[:, :-1].reshape(D, T * B, H), low)
    return g_buf, d_w_hh, g_rows[..., H:].sum(1)


class _GRUScan(torch.autograd.Function):
    """D independent GRU recurrences over time from precomputed input projections (h_0 = 0).

    gi (D, T, B, 3H) = W_ih x + b_ih per direction; w_hh (D, 3H, H); b_hh (D, 3H).
    Returns all hidden states (D, T, B, H).
    """

    @staticmethod
    def forward(
        ctx: FunctionCtx, gi: torch.Tensor, w_hh: torch.Tensor, b_hh: torch.Tensor
    ) -> torch.Tensor:
        ctx.low = low = _low_dtype(gi)
        with full_precision(gi.device.type):
            q = _gate_bias(_accumulator(gi, low), b_hh[:, None, None])  # (D, T, B, 4H)
            hs = _scan(q, w_hh, low)
        ctx.save_for_backward(hs, q, w_hh)
        return hs[:, 1:]

    @staticmethod
    @once_differentiable
    def backward(ctx: FunctionCtx, g_out: torch.Tensor):
        hs, q, w_hh = ctx.saved_tensors
        H = w_hh.shape[-1]
        g_buf, d_w_hh, d_b_hh = _scan_backward(g_out, hs, q, w_hh, ctx.low)
        return g_buf[..., : 3 * H].roll(-H, -1), d_w_hh, d_b_hh


class _GRUInputScan(torch.autograd.Function):
    """:class:`_GRUScan` with the input projections inside (no (D, T, B, 3H) tensor crosses
    autograd, and the input-weight gradient is one product per direction).

    xs (D, T, B, P): each direction's inputs in its own processing order (a reverse direction
    gets the time-flipped window); w_ih (D, 3H, P), b_ih (D, 3H), w_hh (D, 3H, H), b_hh (D, 3H)
    as torch.nn.GRU's per direction. Returns the hidden states (D, T, B, H) in processing order.
    """

    @staticmethod
    def forward(
        ctx: FunctionCtx, xs: torch.Tensor, w_ih: torch.Tensor, b_ih: torch.Tensor,
        w_hh: torch.Tensor, b_hh: torch.Tensor,
    ) -> torch.Tensor:  # fmt: skip
        D, T, B, P = xs.shape
        H = w_hh.shape[-1]
        ctx.low = low = _low_dtype(xs)
        with full_precision(xs.device.type):
            q = w_hh.new_empty(D, T, B, 4 * H)  # w_hh's dtype: xs may be an autocast bf16
            q.copy_(_gate_bias(b_ih, b_hh)[:, None, None])
            w_ih_p = _operand(w_ih.roll(H, 1).transpose(1, 2), low)
            for d in range(D):  # every frame's input product at once
                _add_product(q[d].view(T * B, 4 * H)[:, : 3 * H], xs[d].reshape(T * B, P),
                             w_ih_p[d], low)  # fmt: skip
            hs = _scan(q, w_hh, low)
        ctx.save_for_backward(xs, hs, q, w_ih, w_hh)
        return hs[:, 1:]

    @staticmethod
    @once_differentiable
    def backward(ctx: FunctionCtx, g_out: torch.Tensor):
        xs, hs, q, w_ih, w_hh = ctx.saved_tensors
        D, T, B, P = xs.shape
        H = w_hh.shape[-1]
        low = ctx.low
        g_buf, d_w_hh, d_b_hh = _scan_backward(g_out, hs, q, w_hh, low)
        g_in = g_buf.view(D, T * B, 4 * H)[..., : 3 * H]  # d/d(input projections), (n, r, u)
        d_w_ih = _product(g_in.transpose(1, 2), xs.reshape(D, T * B, P), low).roll(-H, 1)
        d_xs = None
        if ctx.needs_input_grad[0]:
            d_xs = _product(g_in, w_ih.roll(H, 1), low).view(D, T, B, P).to(xs.dtype)
        return d_xs, d_w_ih, g_in.sum(1).roll(-H, 1), d_w_hh, d_b_hh


def _product_into(
    out: torch.Tensor, a: torch.Tensor, b: torch.Tensor, low: torch.dtype | None
) -> torch.Tensor:
    """``out = a @ b`` (2-D) into the fp32 ``out``; ``b`` already an :func:`_operand`."""
    if low is None:
        return torch.mm(a, b, out=out)
    return out.copy_(torch.mm(a.to(low), b))


def _decode_steps(
    x0: torch.Tensor, z_proj: torch.Tensor, h0: torch.Tensor, w_x: torch.Tensor,
    w_hh: torch.Tensor, b_hh: torch.Tensor, out_w: torch.Tensor, out_b: torch.Tensor,
    steps: int, delta: bool, mlp: Sequence[torch.Tensor], low: torch.dtype | None,
) -> tuple[torch.Tensor, tuple[torch.Tensor, ...]]:  # fmt: skip
    """The forward loop of :class:`_AutoregressiveDecode` (its arguments, fp32 tensors, and
    the products' ``low`` dtype): the poses (T, B, P) and the tensors its backward needs."""
    B, P = x0.shape
    H = w_hh.shape[1]
    weights, biases = mlp[0::2], mlp[1::2]
    q = x0.new_empty(steps, B, 4 * H)
    q.copy_(_gate_bias(z_proj, b_hh))  # broadcast over time for a (B, 3H) z_proj
    hs = x0.new_empty(steps + 1, B, H)
    hs[0] = h0
    acts = [x0.new_empty(steps, B, w.shape[0]) for w in weights]
    ys = x0.new_empty(steps, B, P)
    for buf, b in zip((*acts, ys), (*biases, out_b), strict=True):
        buf.copy_(b)  # every step's bias at once: the products below accumulate in place
    w_x_t = _operand(w_x.roll(H, 0).t().contiguous(), low)
    w_hh_t, out_w_t = (_operand(w.t().contiguous(), low) for w in (w_hh, out_w))
    weights_t = [_operand(w.t().contiguous(), low) for w in weights]
    h, y, qc = hs.unbind(0), ys.unbind(0), _cols(q, 0)
    act = [a.unbind(0) for a in acts]
    x = x0
    for t in range(steps):
        _add_product(qc.x[t], x, w_x_t, low)
        _add_product(qc.h[t], h[t], w_hh_t, low)
        _gru_step(qc, t, h[t], h[t + 1])
        a = h[t + 1]
        for k, w_t in enumerate(weights_t):
            a = _add_product(act[k][t], a, w_t, low).tanh_()
        y_t = _add_product(y[t], a, out_w_t, low)
        x = y_t.add_(x) if delta else y_t
    return ys, (x0, ys, hs, q, w_x, w_hh, out_w, *weights, *acts)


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
        ctx.low = low = _low_dtype(x0)
        with full_precision(x0.device.type):
            x0, z_proj, h0 = (_accumulator(x, low) for x in (x0, z_proj, h0))
            ys, saved = _decode_steps(x0, z_proj, h0, w_x, w_hh, b_hh, out_w, out_b, steps,
                                      delta, mlp, low)  # fmt: skip
        ctx.save_for_backward(*saved)
        ctx.delta = delta
        ctx.per_step_input = z_proj.dim() == 3
        ctx.num_layers = len(mlp) // 2
        return ys

    @staticmethod
    @once_differentiable
    def backward(ctx: FunctionCtx, g_ys: torch.Tensor):
        x0, ys, hs, q, w_x, w_hh, out_w, *rest = ctx.saved_tensors
        L, low = ctx.num_layers, ctx.low
        weights, acts = rest[:L], rest[L:]
        T, B, _ = ys.shape
        H = w_hh.shape[1]
        g_ys = _accumulator(g_ys, low)
        w_x_p = _operand(w_x.roll(H, 0), low)  # rows (n, r, u), as the buffer's [0, 3H)
        w_hh_b, out_w_b = _operand(w_hh, low), _operand(out_w, low)
        weights_b = [_operand(w, low) for w in weights]
        g_buf = ys.new_empty(T, B, 4 * H)
        g_y_all = torch.empty_like(ys)  # the total gradient wrt each output pose
        g_pre = [torch.empty_like(a) for a in acts]
        h, g_y, g_in_y = hs.unbind(0), g_y_all.unbind(0), g_ys.unbind(0)
        qc, gc = _cols(q, 0), _cols(g_buf, 0)
        act, pre = [a.unbind(0) for a in acts], [p.unbind(0) for p in g_pre]
        g_y[T - 1].copy_(g_in_y[T - 1])
        carry = None  # d/dh_t from step t + 1 except through the MLP; becomes d/dh_t in place
        for t in range(T - 1, -1, -1):
            g, w = g_y[t], out_w_b
            for k in range(L - 1, -1, -1):
                g = _tanh_backward(_product_into(pre[k][t], g, w, low), act[k][t],
                                   grad_input=pre[k][t])  # fmt: skip
                w = weights_b[k]
            g = _product(g, w, low) if carry is None else _add_product(carry, g, w, low)
            _gru_step_backward(g, h[t], qc, gc, t)
            carry = _add_product(g.mul_(qc.u[t]), gc.h[t], w_hh_b, low)
            if t and ctx.delta:
                _add_product(torch.add(g_in_y[t - 1], g_y[t], out=g_y[t - 1]), gc.x[t], w_x_p,
                             low)  # fmt: skip
            elif t:
                _add_product(g_y[t - 1].copy_(g_in_y[t - 1]), gc.x[t], w_x_p, low)
        g_x0 = _product(gc.x[0], w_x_p, low)
        if ctx.delta:
            g_x0.add_(g_y[0])
        layer_inputs = [hs[1:], *acts]
        d_out_w = _product(_rows(g_y_all).t(), _rows(layer_inputs[-1]), low)
        d_out_b = _rows(g_y_all).sum(0)
        d_mlp: list[torch.Tensor] = []
        for k in range(L):
            d_mlp += [_product(_rows(g_pre[k]).t(), _rows(layer_inputs[k]), low),
                      _rows(g_pre[k]).sum(0)]  # fmt: skip
        g_rows = g_buf.view(T * B, 4 * H)
        d_w_hh = _product(g_rows[:, H:].t(), _rows(hs[:-1]), low)
        x_prev = torch.cat([x0.unsqueeze(0), ys[:-1]], dim=0)
        d_w_x = _product(g_rows[:, : 3 * H].t(), _rows(x_prev), low).roll(-H, 0)
        sums = g_buf.sum(0)  # (B, 4H)
        d_z_proj = (g_buf[..., : 3 * H] if ctx.per_step_input else sums[:, : 3 * H]).roll(-H, -1)
        return (g_x0, d_z_proj, carry, d_w_x, d_w_hh, sums[:, H:].sum(0), d_out_w, d_out_b,
                None, None, *d_mlp)  # fmt: skip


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
    value = checked_int(value, name)
    if even and value % 2:
        raise ValueError(f"{name}: expected an even size (split over two directions), got {value}")
    return value


def _check_modes(
    initial_frame: str, decoder_initial_hidden: str, decoder_time_periods: Sequence[float]
) -> None:
    if initial_frame not in INITIAL_FRAME_MODES:
        raise ValueError(
            f"initial_frame: expected one of {INITIAL_FRAME_MODES}, got {initial_frame!r}"
        )
    if decoder_initial_hidden not in INITIAL_HIDDEN_MODES:
        raise ValueError(
            f"decoder_initial_hidden: expected one of {INITIAL_HIDDEN_MODES}, "
            f"got {decoder_initial_hidden!r}"
        )
    if any(not float(p) > 0 for p in decoder_time_periods):
        raise ValueError(
            f"decoder_time_periods: expected positive periods in frames, got "
            f"{list(decoder_time_periods)}"
        )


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
        _check_modes(initial_frame, decoder_initial_hidden, decoder_time_periods)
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
        params = [
            torch.stack([getattr(rnn, f"{name}_l0"), getattr(rnn, f"{name}_l0_reverse")])
            for name in ("weight_ih", "bias_ih", "weight_hh", "bias_hh")
        ]
        xs = torch.stack([xm, xm.flip(0)])  # each direction's frames in its processing order
        hs = _GRUInputScan.apply(xs, *params)  # (2, T, B, H); direction 1 in reversed time
        # The time mean, [forward | backward] per window (time order is irrelevant to a mean).
        pooled = hs.mean(1).transpose(0, 1).reshape(x.shape[0], -1)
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
