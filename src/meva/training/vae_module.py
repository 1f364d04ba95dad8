"""Training of the motion VAE as a LightningModule: loss, optimiser, schedule, curriculum.

Loss (MEVA_REFERENCE §1.5), per batch of B windows (B, T, 144):

    total = w_rec · Σ(X̂ − X)² / B + w_root · Σ(X̂ − X)²[..., :6] / B + β · KLD,
    KLD = −½ Σ(1 + log σ² − μ² − σ²) / B,

with the paper's weights w_rec = 1, w_root = 20, β = 0.1 (each a config value). Optional levers,
off in the paper recipe: ``space="normalized"`` measures the squared error on per-dimension
standardised poses (the model's normalisation statistics); ``kl_warmup_steps`` ramps β linearly
from 0 over that many optimiser steps; ``initial_weight`` adds w_init · Σ(x_init − X_0)² / B,
which anchors VAErecV2's predicted first "previous" frame on the window's first frame.

Optimisation (§1.6): Adam (default betas, no weight decay), gradient norm clipped to 5, a
learning rate constant for ``constant`` schedule units (epochs or steps) and then decaying
linearly, factor ``1 − (u − constant) / (total − constant + 1)``.

Short-window curriculum (a lever): ``window_curriculum`` lists ``[from_step, window]`` or
``[from_step, window, lr_scale]`` entries; from that optimiser step on every training window is
cropped to a random sub-window of that length (a per-sample start), so the decoder learns short
horizons first, and the learning rate is multiplied by ``lr_scale`` (default 1; it takes effect
at the schedule's interval, so use ``interval: step`` with it).
"""

from __future__ import annotations

import itertools
import logging
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any, Literal

import lightning
import torch

from meva.models.vae import MotionVAE, VAEOutput
from meva.training.lightning_hooks import TrainingHooks
from meva.training.optim import adam_optimizer

log = logging.getLogger(__name__)

__all__ = ["CurriculumStage", "LossWeights", "Schedule", "VAELitModule", "kl_divergence",
           "parse_curriculum"]  # fmt: skip

ARCH_KEYS = ("pose_dim", "latent_dim", "encoder_hidden", "decoder_hidden", "mlp_hidden",
             "init_mlp_hidden", "initial_frame", "delta_decoding", "normalize",
             "decoder_initial_hidden", "decoder_time_periods")  # fmt: skip


def kl_divergence(mu: torch.Tensor, logvar: torch.Tensor) -> torch.Tensor:
    """KL(N(μ, σ²) ‖ N(0, I)) summed over batch and latent dims, divided by the batch size."""
    return -0.5 * (1.0 + logvar - mu.pow(2) - logvar.exp()).sum() / mu.shape[0]


@dataclass(frozen=True)
class LossWeights:
    """The ``vae.loss`` config: weights of the three terms and the optional levers."""

    recon_weight: float = 1.0
    root_weight: float = 20.0
    kld_weight: float = 0.1
    root_dims: int = 6
    space: Literal["raw", "normalized"] = "raw"
    kl_warmup_steps: int = 0
    initial_weight: float = 0.0

    def __post_init__(self) -> None:
        if self.space not in ("raw", "normalized"):
            raise ValueError(f"vae.loss.space: expected 'raw' or 'normalized', got {self.space!r}")
        for name in ("recon_weight", "root_weight", "kld_weight", "initial_weight"):
            if not getattr(self, name) >= 0:
                raise ValueError(f"vae.loss.{name}: expected >= 0, got {getattr(self, name)}")
        if self.root_dims < 0 or self.kl_warmup_steps < 0:
            raise ValueError("vae.loss.root_dims and vae.loss.kl_warmup_steps must be >= 0")

    def beta(self, step: int) -> float:
        """The KLD weight at optimiser step ``step`` (after the linear warm-up)."""
        if self.kl_warmup_steps == 0:
            return self.kld_weight
        return self.kld_weight * min(1.0, step / self.kl_warmup_steps)


@dataclass(frozen=True)
class Schedule:
    """The ``vae.schedule`` config: lr constant for ``constant`` units, linear decay to ``total``.

    ``interval`` is ``"epoch"`` (the original: 500 of 1000 epochs) or ``"step"``.
    """

    interval: Literal["epoch", "step"] = "epoch"
    constant: int = 500
    total: int = 1000

    def __post_init__(self) -> None:
        if self.interval not in ("epoch", "step"):
            raise ValueError(
                f"vae.schedule.interval: expected 'epoch' or 'step', got {self.interval!r}"
            )
        if not 0 <= self.constant <= self.total:
            raise ValueError(
                f"vae.schedule: expected 0 <= constant <= total, got {self.constant}, {self.total}"
            )

    def factor(self, unit: int) -> float:
        """LR multiplier after ``unit`` epochs or steps."""
        return 1.0 - max(0, unit - self.constant) / (self.total - self.constant + 1)


@dataclass(frozen=True)
class CurriculumStage:
    """From optimiser step ``from_step`` on, train on random ``window``-frame crops at
    ``lr_scale`` × the scheduled learning rate."""

    from_step: int
    window: int
    lr_scale: float = 1.0


def parse_curriculum(
    stages: Sequence[Sequence[float]] | None, window: int
) -> tuple[CurriculumStage, ...]:
    """``vae.train.window_curriculum`` as stages, checked against the model's ``window`` (the
    training windows' length): a bad entry raises a ``ValueError`` naming the key."""
    out = []
    for item in stages or ():
        if len(item) not in (2, 3) or (len(item) == 3 and not float(item[2]) > 0):
            raise ValueError(
                "vae.train.window_curriculum: expected [from_step, window] or [from_step, "
                f"window, lr_scale > 0] entries, got {item!r}"
            )
        scale = float(item[2]) if len(item) == 3 else 1.0
        out.append(CurriculumStage(int(item[0]), int(item[1]), scale))
    if any(b.from_step <= a.from_step for a, b in itertools.pairwise(out)):
        raise ValueError("vae.train.window_curriculum: from_step must increase strictly")
    if any(s.window < 2 for s in out):
        raise ValueError("vae.train.window_curriculum: windows must have at least 2 frames")
    too_long = [s.window for s in out if s.window > window]
    if too_long:
        raise ValueError(
            f"vae.train.window_curriculum: window {too_long[0]} is longer than the training "
            f"windows (vae.model.window = {window} frames)"
        )
    return tuple(out)


@dataclass
class _Hyper:
    lr: float
    grad_clip_norm: float
    schedule: Schedule
    loss: LossWeights
    curriculum: tuple[CurriculumStage, ...] = field(default_factory=tuple)


class VAELitModule(TrainingHooks, lightning.LightningModule):
    """Trains a :class:`MotionVAE` built from ``model`` (the ``vae.model`` config mapping).

    Batches are dicts with ``rot6d`` (B, T, 144) (:class:`meva.motion.windows.MotionWindows`).
    Logs ``train/{loss,mse,mse_root,kld,beta,lr,window}`` and ``val/{loss,mse,mse_root,kld}``
    (validation with z = μ on full windows). The architecture is stored in the checkpoint's
    hyper-parameters so a checkpoint of another architecture is refused on load.
    """

    def __init__(
        self,
        model: dict[str, Any],
        lr: float = 1e-4,
        grad_clip_norm: float = 5.0,
        schedule: dict[str, Any] | None = None,
        loss: dict[str, Any] | None = None,
        window_curriculum: Sequence[Sequence[float]] | None = None,
    ) -> None:
        super().__init__()
        model = dict(model)
        self.save_hyperparameters()
        self.vae = MotionVAE(**model)
        if not lr > 0 or not grad_clip_norm > 0:
            raise ValueError(
                f"vae.optim: lr and grad_clip_norm must be > 0, got {lr} and {grad_clip_norm}"
            )
        self.hyper = _Hyper(
            lr=float(lr),
            grad_clip_norm=float(grad_clip_norm),
            schedule=Schedule(**(schedule or {})),
            loss=LossWeights(**(loss or {})),
            curriculum=parse_curriculum(window_curriculum, self.vae.window),
        )

    # -- loss -----------------------------------------------------------------------------------
    def loss_terms(self, out: VAEOutput, x: torch.Tensor, step: int) -> dict[str, torch.Tensor]:
        """The loss's terms for one batch (see the module docstring)."""
        w = self.hyper.loss
        diff = out.recon - x
        if w.space == "normalized":
            diff = diff / self.vae.pose_std
        sq = diff.pow(2)
        B = x.shape[0]
        mse = sq.sum() / B
        mse_root = sq[..., : w.root_dims].sum() / B
        kld = kl_divergence(out.mu, out.logvar)
        beta = w.beta(step)
        total = w.recon_weight * mse + w.root_weight * mse_root + beta * kld
        terms = {"loss": total, "mse": mse, "mse_root": mse_root, "kld": kld,
                 "beta": torch.tensor(beta)}  # fmt: skip
        if w.initial_weight > 0 and out.initial is not None:
            d0 = out.initial - x[:, 0]
            if w.space == "normalized":
                d0 = d0 / self.vae.pose_std
            terms["mse_initial"] = d0.pow(2).sum() / B
            terms["loss"] = total + w.initial_weight * terms["mse_initial"]
        return terms

    def lr_factor(self, unit: int) -> float:
        """The schedule's factor times the curriculum's lr_scale (``unit`` in schedule units)."""
        scale = 1.0
        if self.hyper.schedule.interval == "step":
            for stage in self.hyper.curriculum:
                if unit >= stage.from_step:
                    scale = stage.lr_scale
        return self.hyper.schedule.factor(unit) * scale

    def current_window(self, step: int, full: int) -> int:
        """The training window length at ``step`` (the curriculum's, else the batch's own)."""
        window = full
        for stage in self.hyper.curriculum:
            if step >= stage.from_step:
                window = stage.window
        if window > full:
            raise ValueError(
                f"vae.train.window_curriculum: window {window} is longer than the training "
                f"windows ({full} frames)"
            )
        return window

    @staticmethod
    def _check_batch(x: object) -> torch.Tensor:
        if not isinstance(x, torch.Tensor) or x.dim() != 3:
            raise ValueError(f"batch['rot6d']: expected a (B, T, 144) tensor, got {x!r:.80}")
        if not torch.isfinite(x).all():
            raise ValueError("batch['rot6d']: the windows contain NaN or infinite values")
        return x

    def _crop(self, x: torch.Tensor, window: int) -> torch.Tensor:
        if window == x.shape[1]:
            return x
        starts = torch.randint(0, x.shape[1] - window + 1, (x.shape[0], 1), device=x.device)
        index = (starts + torch.arange(window, device=x.device)).unsqueeze(-1)
        return torch.gather(x, 1, index.expand(-1, -1, x.shape[-1]))

    # -- Lightning hooks ------------------------------------------------------------------------
    def training_step(self, batch: dict, batch_idx: int) -> torch.Tensor:
        x = self._check_batch(batch["rot6d"])
        step = self.global_step
        window = self.current_window(step, x.shape[1])
        x = self._crop(x, window)
        terms = self.loss_terms(self.vae(x), x, step)
        logged = {f"train/{k}": v.detach() for k, v in terms.items()}
        logged["train/lr"] = torch.tensor(self.optimizers().param_groups[0]["lr"])
        logged["train/window"] = torch.tensor(float(window))
        self.log_dict(logged, on_step=True, on_epoch=False)
        self.log("loss", terms["loss"].detach(), prog_bar=True, on_step=True, logger=False)
        return terms["loss"]

    def clip_recipe_gradients(self) -> None:
        """Clip the gradient norm to ``grad_clip_norm`` (part of the recipe, not a Trainer flag)."""
        norm = torch.nn.utils.clip_grad_norm_(self.parameters(), self.hyper.grad_clip_norm)
        if not torch.isfinite(norm):
            raise FloatingPointError(
                f"VAE training diverged at step {self.global_step}: gradient norm "
                f"{norm.item()}; lower vae.optim.lr"
            )
        self.log("train/grad_norm", norm.detach(), on_step=True, on_epoch=False)

    def validation_step(self, batch: dict, batch_idx: int) -> None:
        x = self._check_batch(batch["rot6d"])
        terms = self.loss_terms(self.vae(x), x, self.global_step)
        terms.pop("beta")
        self.log_dict({f"val/{k}": v for k, v in terms.items()}, on_epoch=True,
                      batch_size=x.shape[0], prog_bar=False)  # fmt: skip

    def configure_optimizers(self) -> dict:
        """Adam (torch's fused kernel where it exists: the same update, one pass per tensor;
        ``tests/benchmarks/bench_vae.py`` times the step with it) and the LR schedule."""
        opt = adam_optimizer(list(self.parameters()), lr=self.hyper.lr, weight_decay=0.0)
        sched = torch.optim.lr_scheduler.LambdaLR(opt, self.lr_factor)
        interval = self.hyper.schedule.interval
        return {"optimizer": opt, "lr_scheduler": {"scheduler": sched, "interval": interval}}

    # -- checkpoints (torch's RNG state: TrainingHooks) ---------------------------------------
    def architecture(self) -> dict[str, Any]:
        """The architecture part of the model config (what a checkpoint must match)."""
        return {k: self.hparams["model"][k] for k in ARCH_KEYS if k in self.hparams["model"]}


def architecture_mismatch(stored: dict[str, Any], wanted: dict[str, Any]) -> list[str]:
    """``key: stored → wanted`` for each architecture key that differs (lists compare as lists)."""

    def norm(v: Any) -> Any:
        return list(v) if isinstance(v, tuple | list) else v

    defaults = {k: v.default for k, v in _model_defaults().items()}
    out = []
    for key in ARCH_KEYS:
        a = norm(stored.get(key, defaults.get(key)))
        b = norm(wanted.get(key, defaults.get(key)))
        if a != b:
            out.append(f"{key}: {a!r} in the checkpoint, {b!r} in the config")
    return out


def _model_defaults() -> dict[str, Any]:
    import inspect

    return dict(inspect.signature(MotionVAE.__init__).parameters)


def checkpoint_hparams(path: str, where: str = "checkpoint") -> dict[str, Any]:
    """The hyper-parameters stored in a Lightning checkpoint (loaded with weights_only=True)."""
    from pathlib import Path

    p = Path(path)
    if not p.is_file():
        raise FileNotFoundError(f"{where}: no checkpoint file at {p}")
    try:
        ckpt = torch.load(p, map_location="cpu", weights_only=True)
    except Exception as err:  # any unpickling failure means a bad file
        raise ValueError(f"{where}: {p} is not a readable checkpoint ({err})") from err
    hp = ckpt.get("hyper_parameters") if isinstance(ckpt, dict) else None
    if not isinstance(hp, dict) or "model" not in hp:
        raise ValueError(f"{where}: {p} has no VAE hyper-parameters (not a VAE checkpoint?)")
    return hp


def check_checkpoint_architecture(path: str, model_cfg: dict[str, Any]) -> None:
    """Raise a ValueError naming every architecture key where checkpoint and config differ."""
    hp = checkpoint_hparams(path)
    diffs = architecture_mismatch(dict(hp["model"]), dict(model_cfg))
    if diffs:
        raise ValueError(f"checkpoint {path} is from another VAE architecture: " + "; ".join(diffs))


def steps_per_epoch(epoch_size: int, batch_size: int) -> int:
    """Optimiser steps in one epoch of ``epoch_size`` windows (the last partial batch counts)."""
    return math.ceil(epoch_size / batch_size)
