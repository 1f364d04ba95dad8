"""The optimiser both training stages use: Adam, with torch's fused kernel where it exists."""

from __future__ import annotations

import torch
from torch import nn

__all__ = ["adam_optimizer"]


def adam_optimizer(params: list[nn.Parameter], lr: float, weight_decay: float) -> torch.optim.Adam:
    """Adam with torch's fused kernel where it exists for these parameters (CPU since torch
    2.4, CUDA): the same algorithm, one pass over each tensor instead of several."""
    fused = all(p.device.type in ("cpu", "cuda") and p.is_floating_point() for p in params)
    fused = fused and torch.torch_version.TorchVersion(torch.__version__) >= (2, 4)
    return torch.optim.Adam(params, lr=lr, weight_decay=weight_decay, fused=fused or None)
