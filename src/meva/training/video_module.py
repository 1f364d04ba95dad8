"""Training the video model (MEVA, VIBE or an ablation) as a LightningModule, and sequence-level
prediction, which validation and the ``eval`` stage share.

:class:`VideoLitModule` (MEVA_REFERENCE §4.3):

- training batches are VIBE's mixed batches (2D-only windows first, then 3D windows,
  :func:`meva.video.dataset.mixed_training_set`), one forward pass, :class:`VideoLoss`;
- Adam over every trainable parameter (a frozen VAE has none), lr ``lr``, weight decay
  ``weight_decay``; ``ReduceLROnPlateau`` (min, ``lr_factor``, ``lr_patience``) stepped on the
  **validation** PA-MPJPE after each validation (``lr_schedule="plateau"``, the paper), or a
  per-step cosine from ``lr`` to 0 over ``total_steps`` (``"cosine"``, for short budgets); the
  trainer's checkpoint callback keeps the best epoch by validation PA-MPJPE — the test split is
  never looked at;
- validation runs every validation sequence whole through :func:`predict_sequence` (all windows
  batched, the configured protocol's windows and seams, no post-filter) and scores it with
  :func:`meva.evaluation.evaluate`; logs ``val/{mpjpe,pa_mpjpe,accel_error,...}``;
- with ``w_latent`` > 0 (MEVA on a pretrained VAE only; not in the paper, issue #20) the loss
  adds ``w_latent ·`` :func:`~meva.training.video_losses.latent_match_loss`: E_motion's code
  against the frozen VAE encoder's μ of the ground-truth window, on the windows with SMPL labels
  in every frame (logged ``train/latent``);
- with ``w_vme_motion`` > 0 (MEVA only; not in the paper, issue #20) the loss adds
  ``w_vme_motion ·`` :func:`~meva.training.video_losses.window_motion_loss` of the coarse VME
  joints (the VME pose with the regressed shape, detached) on the windows with 3D labels in
  every frame (logged ``train/vme_motion``);
- with ``w_coarse`` > 0 (MEVA with ``model.motion_code=vae_encoder`` only; not in the paper,
  issue #20) the loss adds ``w_coarse ·`` the same :class:`VideoLoss` on the coarse regressor's
  per-frame pose, shape and camera (the poses whose VAE-encoder μ is the motion code; logged
  ``train/coarse``);
- with a motion discriminator (VIBE's, optional) training switches to manual optimisation: one
  generator step on the losses plus ``w_motion_disc · E[(D(fake) − 1)²]``, then one
  discriminator step on ``w_motion_disc · (E[(D(real) − 1)²] + E[D(fake)²])`` with its own Adam;
  real motion comes from a second loader of mocap windows (batch key ``motion``);
- torch's RNG state is stored in checkpoints (dropout), so a resumed run continues exactly.

:func:`predict_sequence` runs a model over one whole sequence (N, D) with
:func:`meva.evaluation.windows.run_windowed` and stitches 6D pose, shape and camera (and any
extra per-frame output asked for, such as MEVA's coarse VME pose);
:func:`sequence_outputs` then applies an optional rotation post-filter and the body model.
"""

from __future__ import annotations

import logging
from collections.abc import Mapping, Sequence
from typing import Any

import lightning
import numpy as np
import torch
from torch import nn
from torch.utils.data import Dataset

from meva.evaluation.filters import RotationFilter
from meva.evaluation.protocol import EvalSequence, Protocol, evaluate
from meva.evaluation.windows import run_windowed
from meva.geometry.body import BodyModel
from meva.geometry.rotations import rot6d_to_rotmat, rotmat_to_aa
from meva.models.meva import MEVA
from meva.models.projection import parameter_outputs
from meva.precision import full_precision, inference_precision
from meva.training.lightning_hooks import TrainingHooks
from meva.training.optim import adam_optimizer
from meva.training.video_losses import (
    VideoLoss,
    labelled_windows,
    latent_match_loss,
    window_motion_loss,
)
from meva.video.dataset import VideoSequence, owned_tensor

__all__ = [
    "SequenceDataset",
    "VideoLitModule",
    "predict_sequence",
    "sequence_outputs",
]

log = logging.getLogger(__name__)

LR_SCHEDULES = ("plateau", "cosine")

_STITCHED = ("pose_6d", "shape", "cam")


def predict_sequence(
    model: nn.Module,
    features: torch.Tensor,
    window: int,
    overlap: int,
    seam: str,
    chunk_size: int,
    extra: Sequence[str] = (),
    precision: str = "fp32",
) -> dict[str, torch.Tensor]:
    """One sequence's features (N, D) → ``pose_6d`` (N, 144), ``shape`` (N, 10), ``cam`` (N, 3),
    and each per-frame output named in ``extra`` (e.g. MEVA's coarse ``vme_pose_6d`` (N, 144)).

    All windows of the sequence run as batches of at most ``chunk_size`` windows; every output is
    stitched the same way, by the seam mode (``blend`` cross-fades the 6D poses, which are
    re-orthonormalised downstream). Runs under ``torch.no_grad()``; the caller sets eval mode.
    ``precision`` (resolved, :mod:`meva.precision`): ``bf16-mixed`` runs the network under bf16
    autocast; the outputs are fp32 either way. An ``extra`` key the model does not output raises
    a ValueError naming it.
    """
    if not isinstance(features, torch.Tensor) or features.dim() != 2:
        got = tuple(features.shape) if isinstance(features, torch.Tensor) else type(features)
        raise ValueError(f"features: expected one sequence (N, D), got {got}")
    keys = tuple(dict.fromkeys((*_STITCHED, *extra)))

    def run(batch: torch.Tensor) -> dict[str, torch.Tensor]:
        with inference_precision(precision, batch.device.type):
            out = model(batch, with_smpl24=False, with_pose_aa="pose_aa" in keys)
        missing = [k for k in keys if k not in out]
        if missing:
            raise ValueError(f"predict_sequence: {type(model).__name__} outputs no {missing} "
                             f"(it outputs {sorted(out)})")  # fmt: skip
        return {k: out[k].float() for k in keys}

    return run_windowed(run, features, window, overlap, seam, chunk_size)


def sequence_outputs(
    body: BodyModel,
    predicted: Mapping[str, torch.Tensor],
    post_filter: RotationFilter | None = None,
    with_vertices: bool = False,
) -> dict[str, torch.Tensor]:
    """Stitched ``pose_6d``/``shape``/``cam`` of one sequence → ``rotmat`` (N, 24, 3, 3),
    ``pose_aa`` (N, 24, 3), ``shape``, ``cam``, ``joints3d`` (N, 14, 3), ``joints3d_smpl24``
    (N, 24, 3) and, with ``with_vertices``, ``vertices`` (N, V, 3), after the rotation
    ``post_filter`` (applied over time to all 24 joints; None = no filter)."""
    pose_6d = predicted["pose_6d"].float()
    with full_precision(pose_6d.device.type):  # fp32 also inside Lightning's bf16 validation
        rotmat = rot6d_to_rotmat(pose_6d.reshape(-1, 24, 6))
        if post_filter is not None:
            rotmat = post_filter(rotmat)
        shape = predicted["shape"].float()
        out = {
            "rotmat": rotmat,
            "pose_aa": rotmat_to_aa(rotmat),
            "shape": shape,
            "cam": predicted["cam"].float(),
            "joints3d": body.common14(rotmat, shape),
            "joints3d_smpl24": body.joints(rotmat, shape),
        }
        if with_vertices:
            out["vertices"] = body(rotmat, shape).vertices
    return out


class SequenceDataset(Dataset):
    """Whole sequences for validation: item ``i`` is ``{"index", "features" (T, D),
    "joints3d" (T, 14, 3), "valid" (T,)}``; use with ``DataLoader(batch_size=None)``."""

    def __init__(self, sequences: Sequence[VideoSequence]) -> None:
        missing = [s.name for s in sequences if s.joints3d is None]
        if missing:
            raise ValueError(
                f"validation sequences need 3D joints; {len(missing)} have none (e.g. "
                f"{missing[0]!r}): validate on a split of 3D datasets"
            )
        if not sequences:
            raise ValueError("validation: the split has no sequences")
        self.sequences = list(sequences)

    def __len__(self) -> int:
        return len(self.sequences)

    def __getitem__(self, index: int) -> dict[str, Any]:
        seq = self.sequences[index]
        return {
            "index": index,
            "features": owned_tensor(seq.features, np.float32),
            "joints3d": owned_tensor(seq.joints3d, np.float32),
            "valid": owned_tensor(seq.valid, bool),
        }


def _check_latent_weight(model: nn.Module, w_latent: float) -> None:
    """``model.loss.w_latent`` must be ≥ 0, and > 0 only for MEVA on a pretrained (frozen) VAE:
    the target is that VAE's encoder μ."""
    if isinstance(w_latent, bool) or not isinstance(w_latent, int | float) or not w_latent >= 0:
        raise ValueError(f"model.loss.w_latent: expected a weight ≥ 0, got {w_latent!r}")
    if w_latent > 0 and not getattr(model, "pretrained_vae", False):
        raise ValueError(
            f"model.loss.w_latent={w_latent}: the latent-matching loss pulls E_motion's code to "
            f"the frozen pretrained VAE's μ; {type(model).__name__} "
            f"{'has no VAE' if not hasattr(model, 'vae') else 'trains its VAE from scratch'} "
            "(use it with model=meva and model.pretrained_vae=true, or set w_latent to 0)"
        )
    if w_latent > 0 and getattr(model, "tune_encoder", False):
        raise ValueError(f"model.loss.w_latent={w_latent}: the target μ would come from the VAE "
                         "encoder this model trains (motion_code=vae_encoder_tuned); use "
                         "motion_code=vae_encoder or set w_latent to 0")  # fmt: skip


def _check_vme_motion_weight(model: nn.Module, w_vme_motion: float) -> None:
    """``model.loss.w_vme_motion`` must be ≥ 0, and > 0 only for a model with a VME (MEVA)."""
    if (isinstance(w_vme_motion, bool) or not isinstance(w_vme_motion, int | float)
            or not w_vme_motion >= 0):  # fmt: skip
        raise ValueError(f"model.loss.w_vme_motion: expected a weight ≥ 0, got {w_vme_motion!r}")
    if w_vme_motion > 0 and not hasattr(model, "vae"):
        raise ValueError(
            f"model.loss.w_vme_motion={w_vme_motion}: {type(model).__name__} has no coarse VME "
            "motion to supervise (use it with model=meva, or set it to 0)"
        )


def _check_coarse_weight(model: nn.Module, w_coarse: float) -> None:
    """``model.loss.w_coarse`` must be ≥ 0, and > 0 only for a MEVA whose code comes from a
    coarse regressor (``model.motion_code=vae_encoder``)."""
    if isinstance(w_coarse, bool) or not isinstance(w_coarse, int | float) or not w_coarse >= 0:
        raise ValueError(f"model.loss.w_coarse: expected a weight ≥ 0, got {w_coarse!r}")
    if w_coarse > 0 and getattr(model, "coarse_regressor", None) is None:
        raise ValueError(
            f"model.loss.w_coarse={w_coarse}: {type(model).__name__} has no coarse regressor "
            "(it supervises the per-frame poses of model.motion_code=vae_encoder; set it there, "
            "or to 0)"
        )


def _lsgan_real(scores: torch.Tensor) -> torch.Tensor:
    return (scores - 1.0).pow(2).mean()


def _lsgan_fake(scores: torch.Tensor) -> torch.Tensor:
    return scores.pow(2).mean()


class VideoLitModule(TrainingHooks, lightning.LightningModule):
    """Trains a video model (MEVA / VIBE); see the module docstring.

    Args: ``model`` (its ``forward(features, with_smpl24, with_pose_aa)`` returns the output
    dict; an optional ``discriminator`` attribute enables adversarial training), ``loss``, the
    optimiser and schedule settings, ``protocol`` (validation windows/seams; its post-filter is
    not applied), ``eval_chunk_size`` (windows per validation batch), ``w_motion_disc`` and the
    discriminator's ``disc_lr`` / ``disc_weight_decay``, ``w_latent``, ``w_vme_motion`` and
    ``w_coarse`` (the latent-matching, VME-motion and coarse-pose terms' weights; 0 = off, the
    paper).
    """

    def __init__(
        self,
        model: nn.Module,
        loss: VideoLoss,
        protocol: Protocol,
        lr: float = 5e-5,
        weight_decay: float = 0.0,
        lr_patience: int = 5,
        lr_factor: float = 0.1,
        lr_schedule: str = "plateau",
        total_steps: int | None = None,
        grad_clip_norm: float | None = None,
        eval_chunk_size: int = 32,
        val_every_n_epochs: int = 1,
        w_motion_disc: float = 0.5,
        disc_lr: float = 1e-4,
        disc_weight_decay: float = 1e-4,
        w_latent: float = 0.0,
        w_vme_motion: float = 0.0,
        w_coarse: float = 0.0,
    ) -> None:
        super().__init__()
        _check_latent_weight(model, w_latent)
        _check_vme_motion_weight(model, w_vme_motion)
        _check_coarse_weight(model, w_coarse)
        self.w_latent = float(w_latent)
        self.w_vme_motion = float(w_vme_motion)
        self.w_coarse = float(w_coarse)
        if not lr > 0 or weight_decay < 0 or lr_patience < 0 or not 0 < lr_factor < 1:
            raise ValueError(
                "model.training: expected lr > 0, weight_decay ≥ 0, lr_patience ≥ 0 and "
                f"0 < lr_factor < 1; got {lr}, {weight_decay}, {lr_patience}, {lr_factor}"
            )
        if lr_schedule not in LR_SCHEDULES:
            raise ValueError(f"model.training.lr_schedule: expected one of {LR_SCHEDULES}, got "
                             f"{lr_schedule!r}")  # fmt: skip
        if lr_schedule == "cosine" and not (isinstance(total_steps, int) and total_steps > 0):
            raise ValueError(f"lr_schedule='cosine' needs total_steps, a positive int (epochs × "
                             f"iters_per_epoch); got {total_steps!r}")  # fmt: skip
        self.lr_schedule, self.total_steps = lr_schedule, total_steps
        if grad_clip_norm is not None and not grad_clip_norm > 0:
            raise ValueError(
                f"model.training.grad_clip_norm: expected > 0 or null, got {grad_clip_norm}"
            )
        self.model = model
        self.loss = loss
        self.protocol = protocol
        self.lr, self.weight_decay = float(lr), float(weight_decay)
        self.lr_patience, self.lr_factor = int(lr_patience), float(lr_factor)
        self.grad_clip_norm = None if grad_clip_norm is None else float(grad_clip_norm)
        self.eval_chunk_size = int(eval_chunk_size)
        self.val_every_n_epochs = int(val_every_n_epochs)
        self.w_motion_disc = float(w_motion_disc)
        self.disc_lr, self.disc_weight_decay = float(disc_lr), float(disc_weight_decay)
        self.discriminator: nn.Module | None = getattr(model, "discriminator", None)
        self.automatic_optimization = self.discriminator is None
        self._val_sequences: list[EvalSequence] = []
        self.batches_this_session = 0  # training batches run by this process (throughput)

    # ------------------------------------------------------------------ parameters
    def generator_parameters(self) -> list[nn.Parameter]:
        """Every trainable parameter outside the discriminator (a frozen VAE contributes none)."""
        disc = (
            set()
            if self.discriminator is None
            else {id(p) for p in self.discriminator.parameters()}
        )
        return [p for p in self.model.parameters() if p.requires_grad and id(p) not in disc]

    def configure_optimizers(self) -> Any:
        params = self.generator_parameters()
        if not params:
            raise ValueError("the video model has no trainable parameter")
        opt = adam_optimizer(params, self.lr, self.weight_decay)
        if self.lr_schedule == "cosine":
            sched = torch.optim.lr_scheduler.CosineAnnealingLR(opt, T_max=self.total_steps)
            scheduler = {"scheduler": sched, "interval": "step", "frequency": 1}
        else:
            sched = torch.optim.lr_scheduler.ReduceLROnPlateau(
                opt, mode="min", factor=self.lr_factor, patience=self.lr_patience
            )
            scheduler = {"scheduler": sched, "monitor": "val/pa_mpjpe", "interval": "epoch",
                         "frequency": self.val_every_n_epochs, "strict": True}  # fmt: skip
        if self.discriminator is None:
            return {"optimizer": opt, "lr_scheduler": scheduler}
        # Manual optimisation: the cosine is stepped after each generator step, the plateau
        # schedule after each validation.
        disc_params = list(self.discriminator.parameters())
        disc_opt = adam_optimizer(disc_params, self.disc_lr, self.disc_weight_decay)
        return [opt, disc_opt], [sched]

    # ------------------------------------------------------------------ training
    @staticmethod
    def _check_batch(batch: Mapping[str, torch.Tensor]) -> None:
        features = batch.get("features")
        if not isinstance(features, torch.Tensor) or not torch.isfinite(features).all():
            raise ValueError("batch['features']: missing, or contains NaN/inf values")

    def _generator_loss(self, batch: Mapping[str, torch.Tensor]) -> tuple[torch.Tensor, dict]:
        self._check_batch(batch)
        # The axis-angle pose only feeds the motion discriminator (the losses read rotmat).
        pred = self.model(batch["features"], with_smpl24=False,
                          with_pose_aa=self.discriminator is not None)  # fmt: skip
        total, terms = self.loss(pred, batch)
        terms = dict(terms)
        if self.w_latent > 0:
            latent = self._latent_term(pred, batch)
            total = total + self.w_latent * latent
            terms["latent"] = latent.detach()
        if self.w_vme_motion > 0:
            motion = self._vme_motion_term(pred, batch)
            total = total + self.w_vme_motion * motion
            terms["vme_motion"] = motion.detach()
        if self.w_coarse > 0:
            coarse, _ = self.loss(self._coarse_outputs(pred), batch)
            total = total + self.w_coarse * coarse
            terms["coarse"] = coarse.detach()
        if self.discriminator is not None:
            fake = pred["pose_aa"][:, :, 1:].flatten(2)
            adv = _lsgan_real(self.discriminator(fake))
            total = total + self.w_motion_disc * adv
            terms["adv_gen"] = adv.detach()
            terms["_fake"] = fake.detach()
        return total, terms

    def _latent_term(
        self, pred: Mapping[str, torch.Tensor], batch: Mapping[str, torch.Tensor]
    ) -> torch.Tensor:
        """The latent-matching term: ``motion_z`` against the frozen VAE's μ of the labelled
        ground-truth windows (no gradient reaches the VAE)."""
        mask, rot6d = labelled_windows(batch)
        with torch.no_grad():
            mu = self.model.vae.encode(rot6d)[0] if len(rot6d) else rot6d.new_zeros(0)
        return latent_match_loss(pred["motion_z"], mu, mask)

    def _coarse_outputs(self, pred: Mapping[str, torch.Tensor]) -> dict[str, torch.Tensor]:
        """The coarse regressor's per-frame parameters through the body and camera, as the
        outputs :class:`VideoLoss` reads."""
        return parameter_outputs(self.model.body, pred["coarse_pose_6d"], pred["coarse_shape"],
                                 pred["coarse_cam"], with_smpl24=False,
                                 with_pose_aa=False)  # fmt: skip

    def _vme_motion_term(
        self, pred: Mapping[str, torch.Tensor], batch: Mapping[str, torch.Tensor]
    ) -> torch.Tensor:
        """The VME-motion term: the coarse VME pose posed with the (detached) regressed shape,
        its within-window motion against the ground truth's."""
        vme = pred["vme_pose_6d"]
        rotmat = rot6d_to_rotmat(vme.reshape(*vme.shape[:2], -1, 6))
        joints = self.model.body.common14(rotmat, pred["shape"].detach())
        return window_motion_loss(joints, batch["joints3d"], batch["w_3d"])

    def training_step(self, batch: Mapping[str, Any], batch_idx: int) -> torch.Tensor | None:
        video = batch.get("video", batch)
        self.batches_this_session += 1
        total, terms = self._generator_loss(video)
        if not torch.isfinite(total):
            raise FloatingPointError(
                f"video training diverged at step {self.global_step}: loss {total.item()}; "
                "lower model.training.lr"
            )
        fake = terms.pop("_fake", None)
        if self.discriminator is not None:
            self._manual_steps(total, fake, batch["motion"], terms)
        logged = {f"train/{k}": v for k, v in terms.items()}
        logged["train/loss"] = total.detach()
        self.log_dict(logged, on_step=True, on_epoch=False, batch_size=video["features"].shape[0])
        self.log("loss", total.detach(), prog_bar=True, on_step=True, logger=False)
        return total if self.automatic_optimization else None

    def _manual_steps(
        self, total: torch.Tensor, fake: torch.Tensor, real: torch.Tensor, terms: dict
    ) -> None:
        """Generator step, then discriminator step (manual optimisation, VIBE's order)."""
        opt_g, opt_d = self.optimizers()
        opt_g.zero_grad()
        self.manual_backward(total)
        if self.grad_clip_norm is not None:
            torch.nn.utils.clip_grad_norm_(self.generator_parameters(), self.grad_clip_norm)
        opt_g.step()
        if self.lr_schedule == "cosine":
            self.lr_schedulers().step()
        d_real = _lsgan_real(self.discriminator(real))
        d_fake = _lsgan_fake(self.discriminator(fake))
        d_loss = self.w_motion_disc * (d_real + d_fake)
        opt_d.zero_grad()
        self.manual_backward(d_loss)
        opt_d.step()
        terms.update(disc_real=d_real.detach(), disc_fake=d_fake.detach())

    def clip_recipe_gradients(self) -> None:
        """Clip the gradient norm to ``grad_clip_norm`` when set (part of the recipe)."""
        if self.grad_clip_norm is not None:
            norm = torch.nn.utils.clip_grad_norm_(self.generator_parameters(), self.grad_clip_norm)
            self.log("train/grad_norm", norm.detach(), on_step=True, on_epoch=False)

    def on_train_epoch_end(self) -> None:
        self.log("train/lr", float(self.optimizers_list()[0].param_groups[0]["lr"]),
                 on_epoch=True, on_step=False)  # fmt: skip

    def optimizers_list(self) -> list[torch.optim.Optimizer]:
        """The optimisers as a list (generator first)."""
        opts = self.optimizers()
        return list(opts) if isinstance(opts, list | tuple) else [opts]

    # ------------------------------------------------------------------ validation
    def on_validation_epoch_start(self) -> None:
        self._val_sequences = []
        self._set_validating(True)

    def _set_validating(self, value: bool) -> None:
        """Tell a MEVA that its passes now select the checkpoint (its code projection may take
        ``model.code_projection.validation_steps`` there instead of the evaluation's steps)."""
        if isinstance(self.model, MEVA):
            self.model.validating = value

    def validation_step(self, batch: Mapping[str, Any], batch_idx: int) -> None:
        p = self.protocol
        predicted = predict_sequence(self.model, batch["features"], p.window, p.overlap, p.seam,
                                     self.eval_chunk_size)  # fmt: skip
        joints = sequence_outputs(self.model.body, predicted)["joints3d"]
        self._val_sequences.append(
            EvalSequence(
                name=f"val{int(batch['index']):05d}",
                pred_joints=joints,
                gt_joints=batch["joints3d"],
                valid=batch["valid"],
            )
        )

    def on_validation_epoch_end(self) -> None:
        self._set_validating(False)
        if not self._val_sequences:
            return
        result = evaluate(self._val_sequences, self.protocol)
        metrics = {f"val/{k}": float(v) for k, v in result.metrics.items()}
        self.log_dict(metrics, on_epoch=True, prog_bar=False)
        log.info("epoch %d validation: MPJPE %.1f, PA-MPJPE %.1f, ACC-ERR %.2f (%s)",
                 self.current_epoch, metrics["val/mpjpe"], metrics["val/pa_mpjpe"],
                 metrics["val/accel_error"], result.card)  # fmt: skip
        if (not self.automatic_optimization and not self.trainer.sanity_checking
                and self.lr_schedule == "plateau"):  # fmt: skip
            sched = self.lr_schedulers()
            sched.step(metrics["val/pa_mpjpe"])
        self._val_sequences = []
