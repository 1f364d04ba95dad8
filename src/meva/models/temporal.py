"""The temporal encoder of MEVA and VIBE: a GRU over per-frame features, with switches.

One class, :class:`TemporalEncoder`, serves every variant (MEVA_REFERENCE §3.3–3.4):

==================  =====  ==========  ==========  ============  ========  =======
variant             dirs   hidden      activation  linear        residual  pooling
==================  =====  ==========  ==========  ============  ========  =======
MEVA STE            2      1024 / dir  tanh        2048 → 2048   yes       none
MEVA E_motion       2      512 / dir   tanh        1024 → 512    no        mean
VIBE encoder        1      1024        ReLU        1024 → 2048   yes       none
==================  =====  ==========  ==========  ============  ========  =======

Forward: ``y = GRU(x)`` (``num_layers`` stacked, zero initial state; bidirectional layers
concatenate the two directions' outputs), then, when ``linear`` is on, ``y = Linear(act(y))``;
``residual`` adds the input features; ``pooling="mean"`` averages over time. ``hidden_size`` is
**per direction** (torch's convention: the GRU's output has ``hidden_size × directions``
features), as in the original ``nn.GRU(2048, 1024, bidirectional=True)``.

Tensors are batch-major: features (N, T, D) → (N, T, F), or (N, F) with mean pooling.

Speed: the parameters live in a ``torch.nn.GRU`` (its state-dict layout). Without gradients
(inference) the GRU runs as ``nn.GRU``. With gradients, each layer's input projection is one
matrix product over all frames and both directions, and the recurrences of both directions run
in the VAE's fused scan (:class:`meva.models.vae._GRUScan`), whose backward computes the
recurrent weight gradient as one product over all T·N rows after the time loop instead of one
small product and accumulation per step (autograd's per-step form for ``nn.GRU`` on CPU). Both
paths compute the same function (tested in float64).
"""

from __future__ import annotations

from typing import Literal

import torch
from torch import nn
from torch.nn import functional

from meva.models.vae import _GRUScan

__all__ = ["ACTIVATIONS", "POOLINGS", "TemporalEncoder", "make_activation"]

ACTIVATIONS = ("none", "tanh", "relu")
POOLINGS = ("none", "mean")
Activation = Literal["none", "tanh", "relu"]
Pooling = Literal["none", "mean"]


def make_activation(name: str, argument: str) -> nn.Module:
    """The module for an activation name in :data:`ACTIVATIONS` (``none`` = identity)."""
    if name not in ACTIVATIONS:
        raise ValueError(f"{argument}: expected one of {ACTIVATIONS}, got {name!r}")
    return {"none": nn.Identity, "tanh": nn.Tanh, "relu": nn.ReLU}[name]()


def _positive_int(value: object, name: str) -> int:
    if not isinstance(value, int) or isinstance(value, bool) or value < 1:
        raise ValueError(f"{name}: expected a positive integer, got {value!r}")
    return value


class TemporalEncoder(nn.Module):
    """GRU → (activation → linear) → (+ input) → (mean over time); see the module docstring.

    Args:
        input_dim: D, the per-frame feature size.
        output_dim: size of the linear layer's output (must equal ``input_dim`` with
            ``residual``); ignored without ``linear`` (the output is then the GRU's).
        hidden_size: GRU hidden size per direction.
        num_layers: stacked GRU layers.
        bidirectional: run each layer forwards and backwards in time.
        activation: ``none`` | ``tanh`` (MEVA) | ``relu`` (VIBE), between the GRU and the linear
            layer (it exists only with ``linear``: the originals apply it there and only there).
        linear: add the linear layer after the GRU.
        residual: add the input features to the output (needs output size = ``input_dim``).
        pooling: ``none`` (per frame) or ``mean`` (average over time, E_motion's z).
    """

    def __init__(
        self,
        input_dim: int,
        output_dim: int,
        hidden_size: int = 1024,
        num_layers: int = 2,
        bidirectional: bool = True,
        activation: Activation = "tanh",
        linear: bool = True,
        residual: bool = True,
        pooling: Pooling = "none",
    ) -> None:
        super().__init__()
        self.input_dim = _positive_int(input_dim, "input_dim")
        hidden_size = _positive_int(hidden_size, "hidden_size")
        num_layers = _positive_int(num_layers, "num_layers")
        if pooling not in POOLINGS:
            raise ValueError(f"pooling: expected one of {POOLINGS}, got {pooling!r}")
        if not linear and activation != "none":
            raise ValueError(
                f"activation={activation!r} needs linear=true (the activation sits between the "
                "GRU and the linear layer); set activation: none when linear is false"
            )
        self.gru = nn.GRU(input_dim, hidden_size, num_layers, bidirectional=bool(bidirectional))
        gru_out = hidden_size * (2 if bidirectional else 1)
        self.activation = make_activation(activation, "activation")
        if linear:
            self.linear = nn.Linear(gru_out, _positive_int(output_dim, "output_dim"))
            self.output_dim = output_dim
        else:
            self.linear = None
            self.output_dim = gru_out
        if residual and self.output_dim != input_dim:
            raise ValueError(
                f"residual=true adds the input to the output, so the output size must equal "
                f"input_dim={input_dim}; got {self.output_dim}"
            )
        self.residual = bool(residual)
        self.pooling = pooling

    def forward(self, features: torch.Tensor) -> torch.Tensor:
        """Features (N, T, D) → (N, T, output_dim), or (N, output_dim) with mean pooling."""
        if not isinstance(features, torch.Tensor) or features.dim() != 3:
            got = tuple(features.shape) if isinstance(features, torch.Tensor) else type(features)
            raise ValueError(f"features: expected a (N, T, {self.input_dim}) tensor, got {got}")
        if features.shape[-1] != self.input_dim:
            raise ValueError(
                f"features: the encoder reads {self.input_dim}-d features, got "
                f"{features.shape[-1]}-d (shape {tuple(features.shape)})"
            )
        x = features.transpose(0, 1)  # time-major (T, N, ·), as the original
        if torch.is_grad_enabled() and any(p.requires_grad for p in self.gru.parameters()):
            y = self._fused_gru(x)
        else:
            y, _ = self.gru(x)
        if self.linear is not None:
            y = self.linear(self.activation(y))
        y = y.transpose(0, 1)
        if self.residual:
            y = y + features
        if self.pooling == "mean":
            y = y.mean(dim=1)
        return y

    def _fused_gru(self, x: torch.Tensor) -> torch.Tensor:
        """``nn.GRU``'s output (T, N, H·dirs) for time-major ``x`` via the fused scan."""
        gru = self.gru
        suffixes = ["", "_reverse"] if gru.bidirectional else [""]
        y = x
        for layer in range(gru.num_layers):
            names = [f"l{layer}{s}" for s in suffixes]
            # Each direction's input projection: one product over all frames (no weight copy).
            gis = [
                functional.linear(y, getattr(gru, f"weight_ih_{n}"), getattr(gru, f"bias_ih_{n}"))
                for n in names
            ]
            if len(gis) == 2:
                gis[1] = gis[1].flip(0)  # the backward direction scans reversed time
            w_hh = torch.stack([getattr(gru, f"weight_hh_{n}") for n in names], dim=0)
            b_hh = torch.stack([getattr(gru, f"bias_hh_{n}") for n in names], dim=0)
            hs = _GRUScan.apply(torch.stack(gis, dim=0), w_hh, b_hh)  # (dirs, T, N, H)
            outputs = [hs[0]] if len(names) == 1 else [hs[0], hs[1].flip(0)]
            y = torch.cat(outputs, dim=-1)
        return y
