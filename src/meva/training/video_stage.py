"""The ``video`` stage: train a video model (MEVA, VIBE, an ablation) and export it for ``eval``.

:func:`run_video_stage` reads ``cfg.video`` (data), ``cfg.motion`` and ``cfg.body`` (what the
simulated benchmark films, and the body the model poses), ``cfg.model`` (architecture, losses,
training recipe), ``cfg.vae.model`` (the VAE MEVA builds on), ``cfg.trainer`` (Lightning flags)
and ``cfg.seed``, and writes into ``out_dir``:

- ``checkpoints/last.ckpt`` and ``checkpoints/best.ckpt`` (lowest validation PA-MPJPE: model
  selection on the **validation** split only);
- ``model.pt``: the selected weights with the configs needed to rebuild the model (what ``eval``
  reads; :mod:`meva.training.video_model`);
- ``logs/`` (CSV) and ``tb/`` (TensorBoard); ``metrics.json`` (what the function returns).

Validation uses the original trainer's scheme, independent of ``cfg.eval`` (so changing the
evaluation protocol never retrains): non-overlapping windows of ``model.seqlen`` frames (the
last one end-aligned), common-14 joints, hips-midpoint pelvis, valid mask on, no post-filter;
the selected checkpoint is scored with the eval stage's
:func:`~meva.training.eval_stage.evaluate_sequences` under that protocol.

The **mean shape and camera** that initialise the regressor (and VIBE's mean pose) come from the
training split (:func:`training_mean_parameters`), since SPIN's ``smpl_mean_params.npz`` is not
available: the mean of the SMPL-labelled frames' betas, the mean of per-frame least-squares
weak-perspective cameras fitted to the labelled 2D keypoints, and per joint the chordal mean of
the labelled rotations.

Bad input fails before any training: MEVA without a VAE artifact (``FileNotFoundError`` saying to
run ``stage=vae``), a VAE checkpoint of another architecture, a window longer than the VAE's,
unknown ``model`` keys, or features of different sizes across splits.
"""

from __future__ import annotations

import itertools
import json
import logging
import math
import time
import warnings
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import lightning
import numpy as np
import roma
import torch
from lightning.pytorch.callbacks import ModelCheckpoint, TQDMProgressBar
from lightning.pytorch.loggers import CSVLogger, TensorBoardLogger
from omegaconf import DictConfig
from torch.utils.data import DataLoader, DistributedSampler, Sampler

from meva.checks import checked_int
from meva.evaluation.protocol import Protocol
from meva.geometry.body import BodyModel, build_body_model
from meva.geometry.rotations import aa_to_rotmat, rot6d_to_aa, rotmat_to_rot6d
from meva.models.meva import MEVA
from meva.models.vae import MotionVAE
from meva.models.vibe import VIBE
from meva.motion.corpus import load_corpus
from meva.motion.windows import MotionWindows
from meva.plain_config import plain
from meva.precision import run_precision, trainer_precision
from meva.store import atomic_write
from meva.third_party_notices import CHECKPOINT_DIR_WARNING
from meva.training.distributed import is_follower, writes_stage_files
from meva.training.eval_stage import evaluate_sequences
from meva.training.latent_init import init_code_affine
from meva.training.video_losses import VideoLoss
from meva.training.video_model import (
    MODEL_FILE,
    build_video_model,
    check_model_config,
    load_pretrained_vae,
    save_video_model,
)
from meva.training.video_module import SequenceDataset, VideoLitModule
from meva.video.camera import fit_weak_perspective
from meva.video.dataset import (
    VideoDatasetPart,
    VideoSequence,
    collate_windows,
    mixed_training_set,
)
from meva.video.sources import video_split

__all__ = ["run_video_stage", "training_mean_parameters", "validation_protocol"]

log = logging.getLogger(__name__)

_TRAINER_KEYS_OWNED = ("max_epochs", "max_steps", "callbacks", "logger", "default_root_dir",
                       "check_val_every_n_epoch", "reload_dataloaders_every_n_epochs",
                       "gradient_clip_val")  # fmt: skip
_MEAN_CAMERA_FRAMES = 20000  # frames sampled (evenly) to fit the mean camera


# ----------------------------------------------------------------------------------------------
# The VAE MEVA builds on


def _vae_for(
    cfg: DictConfig, vae_checkpoint: str | Path | None
) -> tuple[MotionVAE | None, dict[str, Any] | None]:
    """MEVA's VAE (pretrained, or fresh with ``pretrained_vae=false``) and its constructor
    arguments; (None, None) for VIBE."""
    model = cfg.model
    if model.name != "meva":
        if vae_checkpoint is not None:
            log.info("model=%s uses no VAE; the VAE artifact %s is not read", model.name,
                     vae_checkpoint)  # fmt: skip
        return None, None
    vae_model = dict(plain(cfg.vae.model))
    if model.pretrained_vae:
        return load_pretrained_vae(vae_checkpoint, vae_model)
    log.info("Building the VAE from scratch <model.pretrained_vae=false>: its decoder trains "
             "with the video model")  # fmt: skip
    return MotionVAE(**vae_model), vae_model


# ----------------------------------------------------------------------------------------------
# Data


def _sequences(parts: Mapping[str, VideoDatasetPart]) -> list[VideoSequence]:
    return [s for p in parts.values() for s in p.sequences]


def _feature_dim(splits: Mapping[str, Mapping[str, VideoDatasetPart]]) -> int:
    dims = {(split, s.feature_dim) for split, parts in splits.items() for s in _sequences(parts)}
    sizes = sorted({d for _, d in dims})
    if not sizes:
        raise ValueError("video: the splits have no sequences")
    if len(sizes) > 1:
        raise ValueError(f"video: feature sizes differ across splits/datasets: {sorted(dims)}")
    return sizes[0]


def _chordal_mean_rotation(rotmats: torch.Tensor) -> torch.Tensor:
    """Per joint, the rotation closest (Frobenius) to the mean matrix: (F, J, 3, 3) → (J, 3, 3)."""
    return roma.special_procrustes(rotmats.mean(dim=0))


def training_mean_parameters(
    parts: Mapping[str, VideoDatasetPart], body: BodyModel
) -> dict[str, torch.Tensor]:
    """Mean ``shape`` (10,), ``cam`` (3,) and ``pose_6d`` (144,) of the training split.

    Uses the sequences with SMPL labels (pose and betas): the mean betas; per joint the chordal
    mean rotation (camera-frame root); and the mean of per-frame weak-perspective cameras fitted
    (least squares, confidence-weighted) to the labelled crop keypoints, with the model's joints —
    the body posed by the label *without translation*, so the camera matches what the regressor
    predicts. Raises when no training sequence has SMPL labels.
    """
    labelled = [s for s in _sequences(parts) if s.pose is not None and s.betas is not None]
    if not labelled:
        raise ValueError(
            "the training split has no sequence with SMPL pose and betas labels, needed for the "
            "mean shape/camera/pose that initialise the regressor (SPIN's mean-parameter file "
            "is not used)"
        )
    pose = np.concatenate([np.asarray(s.pose) for s in labelled]).astype(np.float64)
    betas = np.concatenate([np.asarray(s.betas) for s in labelled]).astype(np.float64)
    kp2d = np.concatenate([np.asarray(s.kp2d) for s in labelled]).astype(np.float64)
    rotmats = aa_to_rotmat(torch.from_numpy(pose.reshape(-1, 24, 3)))
    mean_pose = rotmat_to_rot6d(_chordal_mean_rotation(rotmats)).reshape(-1).float()
    step = max(1, pose.shape[0] // _MEAN_CAMERA_FRAMES)
    pick = np.arange(0, pose.shape[0], step)
    conf = kp2d[pick, :, 2]
    keep = conf.sum(axis=1) > 0
    if not keep.any():
        raise ValueError("the SMPL-labelled training frames have no confident 2D keypoint")
    pick, conf = pick[keep], conf[keep]
    with torch.no_grad():
        joints = body.common14(rotmats[pick].float(), torch.from_numpy(betas[pick]).float())
    cams = fit_weak_perspective(joints.double().numpy(), kp2d[pick, :, :2], conf)
    mean = {
        "shape": torch.from_numpy(betas.mean(axis=0)).float(),
        "cam": torch.from_numpy(cams.mean(axis=0)).float(),
        "pose_6d": mean_pose,
    }
    log.info("Mean parameters from %d SMPL-labelled training frames: cam (s, tx, ty) = %s, "
             "|mean betas| = %.3f", pose.shape[0], np.round(mean["cam"].numpy(), 4).tolist(),
             float(mean["shape"].norm()))  # fmt: skip
    return mean


def _set_means(model: MEVA | VIBE, mean: Mapping[str, torch.Tensor]) -> None:
    if isinstance(model, VIBE):
        model.set_mean_parameters(mean["shape"], mean["cam"], mean["pose_6d"])
    else:
        model.set_mean_parameters(mean["shape"], mean["cam"])


def _vae_normalization(
    vae: MotionVAE, parts: Mapping[str, VideoDatasetPart], min_std: float
) -> None:
    """A fresh VAE with ``normalize`` gets its statistics from the training split's SMPL poses."""
    poses = [np.asarray(s.pose) for s in _sequences(parts) if s.pose is not None]
    if not poses:
        raise ValueError(
            "vae.model.normalize=true with a fresh VAE needs SMPL-labelled training frames"
        )
    aa = torch.from_numpy(np.concatenate(poses).astype(np.float64).reshape(-1, 24, 3))
    rot6d = rotmat_to_rot6d(aa_to_rotmat(aa)).reshape(aa.shape[0], -1)
    std = rot6d.std(dim=0).clamp_min(min_std)
    vae.set_normalization(rot6d.mean(dim=0).float(), std.float())


class _MotionWindowCollate:
    """Real mocap windows → (B, W, 69) axis-angle of joints 1–23 (the discriminator's input)."""

    def __call__(self, items: Sequence[dict[str, Any]]) -> torch.Tensor:
        rot6d = torch.stack([item["rot6d"] for item in items])
        aa = rot6d_to_aa(rot6d.reshape(*rot6d.shape[:2], 24, 6))
        return aa[:, :, 1:].flatten(2).float()


class _RankBatches(Sampler[list[int]]):
    """Under DDP, one rank's share of a batch sampler: batches ``rank, rank + world, …``."""

    def __init__(self, batches: Sampler[list[int]], rank: int, world: int) -> None:
        if len(batches) % world:
            raise ValueError(f"batches: {len(batches)} do not split evenly over {world} ranks")
        self.batches, self.rank, self.world = batches, rank, world

    def __len__(self) -> int:
        return len(self.batches) // self.world

    def __iter__(self) -> Any:
        return itertools.islice(iter(self.batches), self.rank, None, self.world)


class _VideoData(lightning.LightningDataModule):
    """Mixed 2D/3D training batches (re-drawn every epoch), whole validation sequences, and, with
    a discriminator, real motion windows.

    Under DDP an epoch's ``iters`` batches (rounded up to a multiple of the world size) are dealt
    out over the ranks, so every optimiser step sees ``world × batch_size`` windows and an epoch
    has ``ceil(iters / world)`` steps; every rank validates on all sequences (the same
    ``val/*`` values everywhere, which the plateau schedule and ``best.ckpt`` depend on)."""

    def __init__(
        self, train: Mapping[str, VideoDatasetPart], val: Sequence[VideoSequence], seqlen: int,
        batch_size: int, ratio_2d: float, iters: int, seed: int, tail: bool, workers: int,
        motion: Any | None,
    ) -> None:  # fmt: skip
        super().__init__()
        self.train_parts, self.val = list(train.values()), SequenceDataset(val)
        self.seqlen, self.batch_size, self.ratio_2d = seqlen, batch_size, ratio_2d
        self.iters, self.seed, self.tail, self.workers = iters, seed, tail, workers
        self.motion = motion

    def _loader(self, dataset: Any, **options: Any) -> DataLoader:
        # A private generator: creating the iterator draws its base seed from it, not from
        # torch's global RNG, so where Lightning builds loaders cannot shift the dropout draws
        # (which a resumed run restores from the checkpoint).
        generator = torch.Generator().manual_seed(self.seed)
        return DataLoader(dataset, num_workers=self.workers, generator=generator,
                          persistent_workers=False, **options)  # fmt: skip

    def train_dataloader(self) -> Any:
        # Called every epoch (reload_dataloaders_every_n_epochs=1), also after a resume, so an
        # epoch's batches depend only on (seed, epoch).
        epoch = self.trainer.current_epoch if self.trainer is not None else 0
        world = self.trainer.world_size if self.trainer is not None else 1
        rank = self.trainer.global_rank if self.trainer is not None else 0
        dataset, sampler = mixed_training_set(
            self.train_parts, self.seqlen, self.batch_size, self.ratio_2d,
            math.ceil(self.iters / world) * world, self.seed, self.tail,
        )  # fmt: skip
        sampler.set_epoch(epoch)
        batches = sampler if world == 1 else _RankBatches(sampler, rank, world)
        loader = self._loader(dataset, batch_sampler=batches, collate_fn=collate_windows)
        if self.motion is None:
            return loader
        self.motion.set_epoch(epoch)
        shard = None if world == 1 else DistributedSampler(self.motion, world, rank, shuffle=False)
        motion = self._loader(self.motion, batch_size=self.batch_size, shuffle=False,
                              sampler=shard, collate_fn=_MotionWindowCollate())  # fmt: skip
        return {"video": loader, "motion": motion}

    def val_dataloader(self) -> DataLoader:
        return self._loader(self.val, batch_size=None, shuffle=False)


def _motion_windows(cfg: DictConfig, seqlen: int, epoch_size: int) -> Any:
    clips = load_corpus(plain(cfg.motion), "train", cfg.paths.get("cache_dir"))
    return MotionWindows(clips, window=seqlen, epoch_size=epoch_size, seed=int(cfg.seed))


# ----------------------------------------------------------------------------------------------
# Validation


def validation_protocol(seqlen: int, fps: float = 30.0) -> Protocol:
    """The original trainer's validation: non-overlapping windows of ``seqlen``, common-14."""
    return Protocol(window=seqlen, overlap=0, seam="none", fps=fps)


# ----------------------------------------------------------------------------------------------
# The video stage


def _trainer(cfg: DictConfig, out_dir: Path, training: Mapping[str, Any]) -> lightning.Trainer:
    trainer_cfg = dict(plain(cfg.trainer))
    clash = sorted(set(trainer_cfg) & {*_TRAINER_KEYS_OWNED, "use_distributed_sampler"})
    if clash:
        raise ValueError(
            f"trainer: {clash} are set by the video stage from model.training; remove them from "
            "the trainer config"
        )
    folder = out_dir / "checkpoints"
    # Two callbacks: Lightning 2.6 writes `save_last` only when the monitored checkpoint was
    # saved in the same step, so a run whose last validation did not improve would resume from
    # an older "last". The second callback (no monitor) always keeps the latest state.
    callbacks: list[lightning.Callback] = [
        ModelCheckpoint(dirpath=folder, filename="best", monitor="val/pa_mpjpe", mode="min",
                        save_top_k=1, save_last=False, auto_insert_metric_name=False,
                        enable_version_counter=False),
        ModelCheckpoint(dirpath=folder, filename="last", monitor=None, save_top_k=1,
                        save_last=False, enable_version_counter=False),
    ]  # fmt: skip
    if trainer_cfg.get("enable_progress_bar", True):
        callbacks.append(TQDMProgressBar(refresh_rate=10))
    loggers = [
        CSVLogger(out_dir, name="logs", version=""),
        TensorBoardLogger(out_dir, name="tb", version="", default_hp_metric=False),
    ]
    return lightning.Trainer(
        **trainer_cfg,
        precision=trainer_precision(cfg),
        max_epochs=int(training["epochs"]),
        check_val_every_n_epoch=int(training["val_every_n_epochs"]),
        reload_dataloaders_every_n_epochs=1,
        use_distributed_sampler=False,  # _VideoData deals the training batches out itself
        callbacks=callbacks,
        logger=loggers,
        default_root_dir=out_dir,
    )


def _check_training(training: Mapping[str, Any]) -> None:
    for key in ("epochs", "iters_per_epoch", "batch_size", "val_every_n_epochs"):
        checked_int(training[key], f"model.training.{key}")
    if training["epochs"] % training["val_every_n_epochs"]:
        raise ValueError(
            f"model.training.epochs={training['epochs']} must be a multiple of "
            f"val_every_n_epochs={training['val_every_n_epochs']} so the last epoch is validated"
        )


def _lit_module(
    cfg: DictConfig,
    model_cfg: Mapping[str, Any],
    train: Mapping[str, VideoDatasetPart],
    feature_dim: int,
    body: BodyModel,
    vae: MotionVAE | None,
) -> VideoLitModule:
    """The video model (MEVA's VAE normalised on ``train`` when it is not pretrained, the mean
    parameters set from ``train``) in its LightningModule with the recipe of ``model.training``."""
    training = model_cfg["training"]
    model = build_video_model(model_cfg, feature_dim, body, vae)
    if isinstance(model, MEVA) and not model.pretrained_vae and model.vae.normalize:
        _vae_normalization(model.vae, train, float(cfg.vae.train.normalize_min_std))
    _set_means(model, training_mean_parameters(train, body))
    if isinstance(model, MEVA) and model.code_affine:  # model.latent_init (not in the paper)
        init_code_affine(model, train)
    loss_cfg = dict(model_cfg["loss"])
    w_motion_disc = float(loss_cfg.pop("w_motion_disc", 0.5))
    w_latent = loss_cfg.pop("w_latent", 0.0)  # not in the paper: absent = off (issue #20)
    w_vme_motion = loss_cfg.pop("w_vme_motion", 0.0)  # likewise
    w_coarse = loss_cfg.pop("w_coarse", 0.0)  # likewise
    return VideoLitModule(
        model=model, loss=VideoLoss(**loss_cfg),
        protocol=validation_protocol(int(model_cfg["seqlen"])),
        lr=training["lr"], weight_decay=training["weight_decay"],
        lr_patience=training["lr_patience"], lr_factor=training["lr_factor"],
        lr_schedule=training.get("lr_schedule", "plateau"),
        total_steps=int(training["epochs"]) * int(training["iters_per_epoch"]),
        grad_clip_norm=training["grad_clip_norm"], eval_chunk_size=training["eval_chunk_size"],
        val_every_n_epochs=training["val_every_n_epochs"], w_motion_disc=w_motion_disc,
        disc_lr=training.get("disc_lr", 1e-4),
        disc_weight_decay=training.get("disc_weight_decay", 1e-4), w_latent=w_latent,
        w_vme_motion=w_vme_motion, w_coarse=w_coarse,
    )  # fmt: skip


def _video_data(
    cfg: DictConfig,
    module: VideoLitModule,
    train: Mapping[str, VideoDatasetPart],
    val_sequences: list[VideoSequence],
    training: Mapping[str, Any],
    seqlen: int,
) -> _VideoData:
    """The training and validation data; the motion windows of the discriminator, if any."""
    motion = None
    if module.discriminator is not None:
        motion = _motion_windows(cfg, seqlen, training["iters_per_epoch"] * training["batch_size"])
    return _VideoData(train, val_sequences, seqlen, training["batch_size"],
                      float(cfg.video.data_2d_ratio), training["iters_per_epoch"], int(cfg.seed),
                      bool(cfg.video.get("tail_window", True)), training["num_workers"],
                      motion)  # fmt: skip


def _fit(
    trainer: lightning.Trainer, module: VideoLitModule, data: _VideoData, ckpt_path: str | None
) -> None:
    with warnings.catch_warnings():
        # A pretrained VAE is frozen in eval mode on purpose (MEVA.train keeps it there).
        warnings.filterwarnings("ignore", message=r"Found \d+ module\(s\) in eval mode")
        # Every DDP rank validates on all sequences, so the epoch values need no sync_dist.
        warnings.filterwarnings("ignore", message=r"It is recommended to use `self.log\(.*sync_")
        # A resumed run's checkpoints/ holds its own last.ckpt, which it resumes from.
        warnings.filterwarnings("ignore", message=CHECKPOINT_DIR_WARNING)
        trainer.fit(module, datamodule=data, ckpt_path=ckpt_path)


def _export_selected(
    cfg: DictConfig,
    out_dir: Path,
    module: VideoLitModule,
    model_cfg: Mapping[str, Any],
    val_sequences: list[VideoSequence],
    vae_cfg: Mapping[str, Any] | None,
    feature_dim: int,
) -> tuple[str, dict[str, Any]]:
    """Load the selected checkpoint (best, else last), validate it and write ``MODEL_FILE``;
    returns what was selected and its validation result."""
    training, seqlen = model_cfg["training"], int(model_cfg["seqlen"])
    best, last = out_dir / "checkpoints" / "best.ckpt", out_dir / "checkpoints" / "last.ckpt"
    chosen = best if best.is_file() else last
    if not chosen.is_file():
        raise RuntimeError(f"video stage: training wrote no checkpoint under {out_dir}")
    state = torch.load(chosen, map_location="cpu", weights_only=True)
    module.load_state_dict(state["state_dict"])
    selected = f"checkpoints/{chosen.name} (epoch {state['epoch']})"
    val = evaluate_sequences(module.model, val_sequences, validation_protocol(seqlen),
                             training["eval_chunk_size"], precision=run_precision(cfg))  # fmt: skip
    save_video_model(out_dir / MODEL_FILE, module.model, model_cfg, vae_cfg, plain(cfg.body),
                     feature_dim, selected, val["metrics"])  # fmt: skip
    return selected, val


def run_video_stage(
    cfg: DictConfig, out_dir: str | Path, resume: bool, vae_checkpoint: str | Path | None
) -> dict[str, Any]:
    """Train the video model ``cfg.model`` describes on ``cfg.video``; see the module docstring.

    ``vae_checkpoint`` is the ``vae`` artifact's ``best.ckpt`` (MEVA with ``pretrained_vae``;
    ignored otherwise). ``resume=True`` continues from ``checkpoints/last.ckpt`` when present.
    Returns the selected checkpoint's validation metrics and the training statistics.
    """
    out_dir = Path(out_dir)
    if not is_follower():  # a DDP follower trains in rank 0's folder and creates nothing
        out_dir.mkdir(parents=True, exist_ok=True)
    model_cfg = plain(cfg.model)
    check_model_config(model_cfg)
    training, seqlen = model_cfg["training"], int(model_cfg["seqlen"])
    _check_training(training)
    lightning.seed_everything(int(cfg.seed), workers=True, verbose=False)
    started = time.perf_counter()

    vae, vae_cfg = _vae_for(cfg, vae_checkpoint)  # first: a missing VAE artifact fails fast
    body = build_body_model(**plain(cfg.body))
    splits = {split: video_split(cfg, split) for split in ("train", "val")}
    feature_dim = _feature_dim(splits)
    val_sequences = [s for s in _sequences(splits["val"]) if s.has_3d]
    module = _lit_module(cfg, model_cfg, splits["train"], feature_dim, body, vae)
    data = _video_data(cfg, module, splits["train"], val_sequences, training, seqlen)
    trainer = _trainer(cfg, out_dir, training)
    last = out_dir / "checkpoints" / "last.ckpt"
    ckpt_path = str(last) if resume and last.is_file() else None
    trainable = sum(p.numel() for p in module.generator_parameters())
    log.info("Video model <model=%s> %s: %.2f M trainable parameters, %d-d features, windows of "
             "%d, %d epochs x %d iterations x %d windows, %s", model_cfg["name"],
             type(module.model).__name__, trainable / 1e6, feature_dim, seqlen,
             training["epochs"], training["iters_per_epoch"], training["batch_size"],
             "resuming from last.ckpt" if ckpt_path else "from scratch")  # fmt: skip
    data_seconds = time.perf_counter() - started
    _fit(trainer, module, data, ckpt_path)
    train_seconds = time.perf_counter() - started - data_seconds
    if not writes_stage_files(trainer):
        log.info("Video training done on rank %d after %d steps; rank 0 evaluates the selected "
                 "checkpoint and exports %s", trainer.global_rank, trainer.global_step,
                 MODEL_FILE)  # fmt: skip
        return {"global_step": int(trainer.global_step), "train_seconds": train_seconds}

    selected, val = _export_selected(cfg, out_dir, module, model_cfg, val_sequences, vae_cfg,
                                     feature_dim)  # fmt: skip
    frames = module.batches_this_session * training["batch_size"] * seqlen * trainer.world_size
    metrics = {
        "model": model_cfg["name"], "selected": selected, "checkpoint": MODEL_FILE,
        "val": val["metrics"], "val_card": val["card"],
        "global_step": int(trainer.global_step), "epochs": int(trainer.current_epoch),
        "trainable_parameters": int(trainable), "feature_dim": int(feature_dim),
        "data_seconds": data_seconds, "train_seconds": train_seconds,
        "train_frames_per_s": frames / train_seconds if train_seconds > 0 else float("nan"),
        "optimized_metric": val["metrics"]["pa_mpjpe"],
    }  # fmt: skip
    with atomic_write(out_dir / "metrics.json", "w") as stream:
        stream.write(json.dumps(metrics, indent=2))
    log.info("Video stage done: selected %s, validation MPJPE %.1f / PA-MPJPE %.1f / ACC-ERR "
             "%.2f", selected, val["metrics"]["mpjpe"], val["metrics"]["pa_mpjpe"],
             val["metrics"]["accel_error"])  # fmt: skip
    return metrics
