"""The numeric precision of training and inference: ``fp32`` or ``bf16-mixed``.

One switch, the root config's ``precision``: ``auto`` (the default), ``fp32`` or ``bf16-mixed``.
``auto`` resolves per machine: ``bf16-mixed`` where the hardware runs bf16 matrix products
natively (a CPU with AVX512-BF16 or AMX, as oneDNN reports it; a CUDA device that supports bf16),
``fp32`` otherwise. The resolved value, never ``auto``, enters every stage key, the provenance and
the protocol card, so runs of different precisions are different artifacts.

``bf16-mixed`` is the usual mixed precision: parameters, optimiser state, recurrent states and
every accumulation stay fp32; matrix products take bf16 operands (Lightning's ``bf16-mixed`` for
training, ``torch.autocast`` for inference and evaluation). What must stay exact runs in fp32
under :func:`full_precision`: 6D → rotation matrices, the body model's kinematics and skinning,
the losses and the metrics (``docs/precision.md``).

An explicit ``bf16-mixed`` on hardware without native bf16 still runs (torch emulates it) but is
slower than fp32; that is logged as a warning, never done silently.
"""

from __future__ import annotations

import contextlib
import logging
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import torch
from omegaconf import OmegaConf

__all__ = [
    "PRECISIONS",
    "autocast_dtype",
    "full_precision",
    "hardware_bf16",
    "inference_precision",
    "lightning_precision",
    "resolve_precision",
    "run_precision",
    "trainer_precision",
]

log = logging.getLogger(__name__)

PRECISIONS = ("auto", "fp32", "bf16-mixed")
_LIGHTNING = {"fp32": "32-true", "bf16-mixed": "bf16-mixed"}
_CPU_BF16_FLAGS = ("avx512_bf16", "amx_bf16")


def _cpu_flags(cpuinfo: Path = Path("/proc/cpuinfo")) -> set[str]:
    """The CPU's feature flags from ``cpuinfo`` (empty where the file does not exist)."""
    try:
        text = cpuinfo.read_text()
    except OSError:
        return set()
    for line in text.splitlines():
        if line.startswith("flags"):
            return set(line.partition(":")[2].split())
    return set()


def hardware_bf16(device_type: str = "cpu") -> bool:
    """Whether ``device_type`` (``cpu`` or ``cuda``) runs bf16 matrix products natively.

    CPU: oneDNN's own check (AVX512-BF16, AMX or better), or the AVX512-BF16 / AMX-BF16 flags of
    ``/proc/cpuinfo`` where torch was built without oneDNN. CUDA: ``torch.cuda.is_bf16_supported``.
    """
    if device_type == "cuda":
        return torch.cuda.is_available() and torch.cuda.is_bf16_supported()
    if device_type != "cpu":
        raise ValueError(f"device_type: expected 'cpu' or 'cuda', got {device_type!r}")
    check = getattr(torch.ops.mkldnn, "_is_mkldnn_bf16_supported", None)
    if check is not None and torch.backends.mkldnn.is_available():
        return bool(check())
    return bool(_cpu_flags() & set(_CPU_BF16_FLAGS))


def _device_type(accelerator: str) -> str:
    """The torch device type a Lightning ``accelerator`` name trains on."""
    if accelerator in ("gpu", "cuda"):
        return "cuda"
    if accelerator == "auto":
        return "cuda" if torch.cuda.is_available() else "cpu"
    return "cpu"


def resolve_precision(requested: str, accelerator: str = "cpu") -> str:
    """``requested`` (one of :data:`PRECISIONS`) as ``fp32`` or ``bf16-mixed`` for this machine.

    ``auto`` picks ``bf16-mixed`` where :func:`hardware_bf16` holds for the accelerator's device
    and ``fp32`` otherwise; an explicit ``bf16-mixed`` without native support is kept but warned
    about (emulated bf16 is slower than fp32).
    """
    if requested not in PRECISIONS:
        raise ValueError(f"precision: expected one of {list(PRECISIONS)}, got {requested!r}")
    device = _device_type(str(accelerator))
    native = hardware_bf16(device)
    if requested == "auto":
        return "bf16-mixed" if native else "fp32"
    if requested == "bf16-mixed" and not native:
        log.warning(
            "precision=bf16-mixed on a %s without native bf16 (no AVX512-BF16/AMX): torch "
            "emulates it, slower than precision=fp32", device
        )  # fmt: skip
    return requested


def run_precision(cfg: Any) -> str:
    """The resolved precision of a composed run config: its ``precision`` (default ``auto``) on
    its ``trainer.accelerator`` (default ``cpu``)."""
    requested = str(OmegaConf.select(cfg, "precision", default="auto"))
    accelerator = str(OmegaConf.select(cfg, "trainer.accelerator", default="cpu"))
    return resolve_precision(requested, accelerator)


def lightning_precision(precision: str) -> str:
    """Lightning's ``Trainer(precision=...)`` value for a resolved precision."""
    try:
        return _LIGHTNING[precision]
    except KeyError:
        raise ValueError(
            f"precision: expected a resolved precision {list(_LIGHTNING)}, got {precision!r}"
        ) from None


def trainer_precision(cfg: Any) -> str:
    """Lightning's precision for a run config's trainer; refuses a ``trainer.precision`` (the one
    switch is the root ``precision``, which the stage keys hash resolved)."""
    if OmegaConf.select(cfg, "trainer.precision", default=None) is not None:
        raise ValueError(
            f"trainer.precision={cfg.trainer.precision}: the precision is the root key "
            "`precision` (auto | fp32 | bf16-mixed), e.g. `python src/run.py precision=fp32`"
        )
    return lightning_precision(run_precision(cfg))


def autocast_dtype(device_type: str) -> torch.dtype | None:
    """The dtype autocast lowers matrix products to on ``device_type`` now (``None``: off)."""
    if torch.is_autocast_enabled(device_type):
        return torch.get_autocast_dtype(device_type)
    return None


@contextlib.contextmanager
def inference_precision(precision: str, device_type: str = "cpu") -> Iterator[None]:
    """Autocast to bf16 for inference and evaluation under ``bf16-mixed``; for ``fp32`` nothing
    changes (an enclosing autocast, e.g. Lightning's during validation, stays on)."""
    lightning_precision(precision)  # validates
    if precision != "bf16-mixed":
        yield
        return
    with torch.autocast(device_type, dtype=torch.bfloat16):
        yield


@contextlib.contextmanager
def full_precision(device_type: str = "cpu") -> Iterator[None]:
    """Autocast off: what runs inside computes in its inputs' dtype (cast them to fp32)."""
    with torch.autocast(device_type, enabled=False):
        yield
