"""The ``vae`` stage: corpus → augmentation → training → reconstruction metrics on held-out motion.

:func:`run_vae_stage` reads ``cfg.motion`` (corpus), ``cfg.augment`` (FR/LR/RR/time reversal),
``cfg.vae`` (model, loss, optimiser, schedule, training budget, evaluation), ``cfg.trainer``
(Lightning Trainer flags), ``cfg.body`` and ``cfg.seed``, and writes into ``out_dir``:

- ``last.ckpt`` and ``best.ckpt`` (lowest ``vae.train.monitor`` on the validation windows);
- ``logs/`` (CSV) and ``tb/`` (TensorBoard);
- ``metrics.json``: per held-out split, the VAE (best checkpoint), the static oracle and PCA
  (:mod:`meva.training.vae_eval`), with the protocol;
- ``metrics.md``: the same as a table, also logged.

Under DDP (``trainer=ddp``/``ddp_spawn``) every rank trains on its share of each epoch's
windows and validates on all of them (the same ``val/*`` values on every rank, so all ranks agree
on ``best.ckpt``); only rank 0 evaluates and writes ``metrics.json``/``metrics.md``: a follower
(:mod:`meva.training.distributed`) returns right after ``fit``.

Bad input fails before training starts: a split with no clip as long as the window, NaN
poses (refused by :class:`~meva.motion.clip.MotionClip` and again per batch), or a ``last.ckpt``
from another architecture when resuming.
"""

from __future__ import annotations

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
import torch
from lightning.pytorch.callbacks import ModelCheckpoint, TQDMProgressBar
from lightning.pytorch.loggers import CSVLogger, TensorBoardLogger
from omegaconf import DictConfig
from torch.utils.data import DataLoader, DistributedSampler

from meva.geometry.body import build_body_model
from meva.motion.augment import AugmentConfig, augment_corpus
from meva.motion.clip import MotionClip
from meva.motion.corpus import (
    CorpusPart,
    corpus_label,
    describe_split,
    load_corpus,
    load_parts,
    part_weights,
)
from meva.motion.windows import MotionWindows, whole_windows
from meva.plain_config import plain
from meva.precision import run_precision, trainer_precision
from meva.third_party_notices import CHECKPOINT_DIR_WARNING
from meva.training.distributed import is_follower, writes_stage_files
from meva.training.vae_eval import (
    PCAReference,
    evaluate_reconstruction,
    format_table,
    held_out_windows,
)
from meva.training.vae_module import (
    VAELitModule,
    check_checkpoint_architecture,
    parse_curriculum,
    steps_per_epoch,
)

log = logging.getLogger(__name__)

__all__ = ["run_vae_stage"]


def _check_window_coverage(clips: Sequence[MotionClip], window: int, what: str) -> None:
    if not clips:
        raise ValueError(f"{what}: the corpus returned no clips")
    longest = max(c.num_frames for c in clips)
    if longest < window:
        raise ValueError(
            f"{what}: no clip is as long as the VAE window vae.model.window = {window} frames "
            f"(the longest of {len(clips)} clips has {longest}); use longer clips or a "
            "shorter window"
        )


def _normalization(
    windows: MotionWindows, min_std: float
) -> tuple[torch.Tensor, torch.Tensor]:  # fmt: skip
    """Per-dimension mean and std (144,) over every frame of the training clips (std ≥ min_std)."""
    frames = np.concatenate(windows.rot6d, axis=0).astype(np.float64)
    mean, std = frames.mean(0), frames.std(0)
    return torch.as_tensor(mean), torch.as_tensor(np.maximum(std, min_std))


def _sample_windows(dataset: MotionWindows, count: int) -> torch.Tensor:
    """The first ``count`` training windows of epoch 0, whichever epoch training ended on (so
    the PCA reference depends on the data, not on the VAE's training budget)."""
    epoch = dataset.epoch
    dataset.set_epoch(0)
    try:
        count = min(count, len(dataset))
        return torch.stack([dataset[i]["rot6d"] for i in range(count)])
    finally:
        dataset.set_epoch(epoch)


_SYNC_DIST_WARNING = r"It is recommended to use `self.log\(.*sync_dist=True"
_TRAINER_KEYS_OWNED = ("max_epochs", "max_steps", "check_val_every_n_epoch",
                       "reload_dataloaders_every_n_epochs", "use_distributed_sampler",
                       "callbacks", "logger", "default_root_dir")  # fmt: skip


def _trainer(cfg: DictConfig, out_dir: Path, train_cfg: dict) -> lightning.Trainer:
    trainer_cfg = plain(cfg.trainer)
    clash = sorted(set(trainer_cfg) & set(_TRAINER_KEYS_OWNED))
    if clash:
        raise ValueError(
            f"trainer: {clash} are set by the vae stage (from vae.train); remove them from the "
            "trainer config"
        )
    callbacks: list[lightning.Callback] = [
        # best.ckpt: lowest validation metric.
        ModelCheckpoint(dirpath=out_dir, filename="best", monitor=train_cfg["monitor"],
                        mode="min", save_top_k=1, auto_insert_metric_name=False,
                        enable_version_counter=False),
    ]  # fmt: skip
    if trainer_cfg.get("enable_progress_bar", True):
        refresh = max(1, int(train_cfg.get("progress_refresh", 10)))
        callbacks.append(TQDMProgressBar(refresh_rate=refresh))
    loggers = [
        CSVLogger(out_dir, name="logs", version=""),
        TensorBoardLogger(out_dir, name="tb", version="", default_hp_metric=False),
    ]
    trainer = lightning.Trainer(
        **trainer_cfg,
        precision=trainer_precision(cfg),
        max_epochs=train_cfg["max_epochs"],
        max_steps=train_cfg["max_steps"],
        check_val_every_n_epoch=train_cfg["check_val_every_n_epoch"],
        reload_dataloaders_every_n_epochs=1,
        use_distributed_sampler=False,  # _WindowData shards the training windows itself
        callbacks=callbacks,
        logger=loggers,
        default_root_dir=out_dir,
    )
    # last.ckpt: written at the end of every epoch's last batch (Lightning resumes cleanly from
    # a batch-end checkpoint, not from one taken inside validation). Added once the Trainer
    # knows its world size: under DDP a rank's epoch is its share of the windows.
    per_rank = math.ceil(int(train_cfg["epoch_size"]) / trainer.world_size)
    steps = steps_per_epoch(per_rank, int(train_cfg["batch_size"]))
    trainer.callbacks.append(
        ModelCheckpoint(dirpath=out_dir, filename="last", every_n_train_steps=steps,
                        save_top_k=1, monitor=None, enable_version_counter=False)
    )  # fmt: skip
    return trainer


class _WindowData(lightning.LightningDataModule):
    """Training windows (re-seeded every epoch; under DDP each rank takes every world-size-th
    window, as Lightning's DistributedSampler would) and fixed validation windows (all of them on
    every rank)."""

    def __init__(self, train: MotionWindows, val: torch.Tensor, batch_size: int, workers: int):
        super().__init__()
        self.train, self.val = train, val
        self.batch_size, self.workers = batch_size, workers

    def train_dataloader(self) -> DataLoader:
        # Called every epoch (reload_dataloaders_every_n_epochs=1), also after a resume, so
        # the epoch's windows depend only on (seed, epoch, index).
        self.train.set_epoch(self.trainer.current_epoch if self.trainer else 0)
        sampler = None
        if self.trainer is not None and self.trainer.world_size > 1:
            sampler = DistributedSampler(self.train, num_replicas=self.trainer.world_size,
                                         rank=self.trainer.global_rank, shuffle=False)  # fmt: skip
        return DataLoader(self.train, batch_size=self.batch_size, shuffle=False, sampler=sampler,
                          num_workers=self.workers, drop_last=False)  # fmt: skip

    def val_dataloader(self) -> DataLoader:
        items = [{"rot6d": w} for w in self.val.float()]
        return DataLoader(items, batch_size=self.batch_size, shuffle=False)


def _load_splits(
    cfg: DictConfig, eval_splits: Sequence[str]
) -> tuple[list[CorpusPart], dict[str, list[MotionClip]]]:
    """The training split by corpus (one part unless ``motion`` is a mix) and every split's
    clips (the held-out ones a mix's corpora give, concatenated)."""
    cache = cfg.paths.get("cache_dir") if "paths" in cfg else None
    motion = plain(cfg.motion)
    needed = ["train", *[s for s in eval_splits if s != "train"]]
    if "val" not in needed:
        needed.append("val")
    train = load_parts(motion, "train", cache)
    clips = {"train": [c for part in train for c in part.clips]}
    clips |= {split: load_corpus(motion, split, cache) for split in needed if split != "train"}
    return train, clips


def _evaluate(
    module: VAELitModule, cfg: DictConfig, clips: dict[str, list[MotionClip]],
    train_windows: MotionWindows, eval_cfg: dict,
) -> dict[str, Any]:  # fmt: skip
    model = module.vae.float()
    window = model.window
    body = build_body_model(**plain(cfg.body))
    held_out = [
        held_out_windows(clips[s], window, s, seed=eval_cfg["root_seed"],
                         root_mode=eval_cfg["root_mode"], max_windows=eval_cfg["max_windows"])
        for s in eval_cfg["splits"]
    ]  # fmt: skip
    pca = None
    if eval_cfg["pca_windows"]:
        fit = _sample_windows(train_windows, int(eval_cfg["pca_windows"]))
        pca = PCAReference(fit, model.latent_dim, seed=int(cfg.seed))
        log.info("PCA reference: %d components on %d training windows, %.1f%% of the variance",
                 model.latent_dim, fit.shape[0], 100 * pca.explained)  # fmt: skip
    results = evaluate_reconstruction(model, body, held_out, pca, run_precision(cfg))
    return {
        "protocol": {
            "joint_set": "common14", "pelvis": "hips_midpoint", "window": window,
            "windows": "non-overlapping whole windows from each clip's start",
            "root": f"random per window ({eval_cfg['root_mode']}), seed {eval_cfg['root_seed']}",
            "z": "mu", "fps": 30, "precision": run_precision(cfg),
            "units": {"mpjpe": "mm", "pa_mpjpe": "mm", "accel_error": "mm/frame^2",
                      "accel": "mm/frame^2"},
            "static_oracle": "per-joint chordal mean rotation of the window, held",
            "pca": None if pca is None else {"dim": model.latent_dim, "explained": pca.explained},
        },
        "splits": results,
    }  # fmt: skip


def _cotraining_part(cfg: DictConfig, augment: AugmentConfig, seed: int) -> CorpusPart | None:
    """The augmented train split of ``vae.cotrain.corpus`` with its share (None: no co-training)."""
    cotrain = plain(cfg.vae.get("cotrain")) or {}
    corpus, share = cotrain.get("corpus"), float(cotrain.get("share", 0.0))
    if corpus is None:
        return None
    if not 0.0 < share < 1.0:
        raise ValueError(f"vae.cotrain.share: expected a fraction in (0, 1), got {share}")
    cache = cfg.paths.get("cache_dir") if "paths" in cfg else None
    name = str(cotrain.get("name"))
    extra = augment_corpus(load_corpus(corpus, "train", cache, label=name), augment, seed=seed)
    return CorpusPart(f"vae.cotrain={name}", share, extra)


def _training_parts(
    cfg: DictConfig, train: Sequence[CorpusPart], augment: AugmentConfig, window: int
) -> tuple[list[MotionClip], list[float] | None]:
    """Augmented training clips of every corpus (``motion``'s parts, then ``vae.cotrain``'s) and
    the clip weights that draw each corpus's share of the windows (None: one corpus, uniform).

    Part k is augmented with seed ``cfg.seed + k``; co-training scales ``motion``'s shares by
    ``1 - vae.cotrain.share``.
    """
    seed = int(cfg.seed)
    parts = [
        CorpusPart(p.name, p.share, augment_corpus(p.clips, augment, seed=seed + k))
        for k, p in enumerate(train)
    ]
    for part in parts:
        _check_window_coverage(part.clips, window, f"augment={augment.name} training clips of "
                               f"motion={part.name}")  # fmt: skip
    extra = _cotraining_part(cfg, augment, seed + len(parts))
    if extra is not None:
        _check_window_coverage(extra.clips, window, f"{extra.name} training clips")
        parts = [CorpusPart(p.name, p.share * (1.0 - extra.share), p.clips) for p in parts]
        parts.append(extra)
    windows = [float(whole_windows(p.clips, window).sum()) for p in parts]
    if len(parts) > 1:
        log.info("Training corpora: %s", "; ".join(
            f"{p.name}: {len(p.clips)} clips ({w:.0f} windows), {100 * p.share:.0f}% of the "
            "training windows" for p, w in zip(parts, windows, strict=True)))  # fmt: skip
    return [c for p in parts for c in p.clips], part_weights(parts, windows)


def _build_data(
    cfg: DictConfig, window: int, train_cfg: dict, eval_cfg: dict
) -> tuple[dict[str, list[MotionClip]], list[MotionClip], MotionWindows, torch.Tensor]:
    """Corpus splits, augmented training clips, training windows and validation windows."""
    train_parts, clips = _load_splits(cfg, eval_cfg["splits"])
    label = corpus_label(plain(cfg.motion))
    for split, split_clips in clips.items():
        log.info("%s", describe_split(split_clips, label, split, window))
        _check_window_coverage(split_clips, window, f"motion={label} split {split}")
    augment = AugmentConfig.from_cfg(cfg.augment)
    train_clips, weights = _training_parts(cfg, train_parts, augment, window)
    train_windows = MotionWindows(train_clips, window=window,
                                  epoch_size=int(train_cfg["epoch_size"]), seed=int(cfg.seed),
                                  time_reverse_prob=augment.time_reverse_prob,
                                  joint_offset_std=math.radians(augment.joint_offset_deg),
                                  clip_weights=weights)  # fmt: skip
    val = held_out_windows(clips["val"], window, "val", seed=eval_cfg["root_seed"],
                           root_mode=eval_cfg["root_mode"],
                           max_windows=int(train_cfg["val_windows"]))  # fmt: skip
    return clips, train_clips, train_windows, val.rot6d


def _build_module(vae: dict, train_windows: MotionWindows, init_from: str | None) -> VAELitModule:
    """The LightningModule, with normalisation statistics, optionally initialised from a file."""
    train_cfg = vae["train"]
    module = VAELitModule(model=vae["model"], lr=vae["optim"]["lr"],
                          grad_clip_norm=vae["optim"]["grad_clip_norm"],
                          schedule=vae["schedule"], loss=vae["loss"],
                          window_curriculum=train_cfg["window_curriculum"])  # fmt: skip
    if module.vae.normalize:
        mean, std = _normalization(train_windows, float(train_cfg["normalize_min_std"]))
        module.vae.set_normalization(mean, std)
    if init_from:
        # Fine-tuning: weights and normalisation statistics come from the given checkpoint.
        state = torch.load(init_from, map_location="cpu", weights_only=True)["state_dict"]
        module.load_state_dict(state)
        log.info("VAE initialised from <vae.train.init_from=%s>", init_from)
    return module


def _checkpoint_step(path: Path) -> int:
    """The optimiser step a Lightning checkpoint was saved at (memory-mapped: weights unread)."""
    return int(torch.load(path, map_location="cpu", weights_only=True, mmap=True)["global_step"])


def _load_weights(module: VAELitModule, out_dir: Path) -> Path | None:
    """Load best.ckpt (else last.ckpt) into ``module``; returns the file used."""
    for name in ("best.ckpt", "last.ckpt"):
        path = out_dir / name
        if path.is_file():
            state = torch.load(path, map_location="cpu", weights_only=True)["state_dict"]
            module.load_state_dict(state)
            return path
    return None


def _starting_point(
    last: Path, resume: bool, vae: Mapping[str, Any]
) -> tuple[str | None, str | None]:
    """(checkpoint to resume, checkpoint to initialise from), each checked against the model
    config, with the window curriculum; both None for training from scratch."""
    model_cfg, train_cfg = vae["model"], vae["train"]
    ckpt_path = str(last) if resume and last.is_file() else None
    init_from = None if ckpt_path else train_cfg.get("init_from")
    for path in (ckpt_path, init_from):
        if path:
            check_checkpoint_architecture(str(path), model_cfg)
    parse_curriculum(train_cfg["window_curriculum"], int(model_cfg["window"]))
    return ckpt_path, init_from


def run_vae_stage(cfg: DictConfig, out_dir: Path, resume: bool) -> dict[str, Any]:
    """Train and evaluate the motion VAE ``cfg`` describes; returns the metrics (see module doc).

    ``resume=True`` continues from ``out_dir/last.ckpt`` when it exists (after checking that it
    is the same architecture); otherwise training starts from scratch, or from
    ``vae.train.init_from``.
    """
    out_dir = Path(out_dir)
    if not is_follower():  # a DDP follower trains in rank 0's folder and creates nothing
        out_dir.mkdir(parents=True, exist_ok=True)
    vae = plain(cfg.vae)
    model_cfg, train_cfg, eval_cfg = vae["model"], vae["train"], vae["eval"]
    window = int(model_cfg["window"])
    lightning.seed_everything(int(cfg.seed), workers=True, verbose=False)
    started = time.perf_counter()

    last = out_dir / "last.ckpt"
    ckpt_path, init_from = _starting_point(last, resume, vae)  # fails before any data is loaded

    clips, train_clips, train_windows, val = _build_data(cfg, window, train_cfg, eval_cfg)
    module = _build_module(vae, train_windows, init_from)
    data = _WindowData(train_windows, val, int(train_cfg["batch_size"]),
                       int(train_cfg["num_workers"]))  # fmt: skip
    trainer = _trainer(cfg, out_dir, train_cfg)
    log.info("VAE <vae=%s> on %d training clips (%d frames), window %d, %s",
             vae["name"], len(train_clips), sum(c.num_frames for c in train_clips), window,
             f"resuming from last.ckpt (step {_checkpoint_step(last)})" if ckpt_path else
             f"starting from {init_from}" if init_from else "from scratch")  # fmt: skip
    data_seconds = time.perf_counter() - started
    with warnings.catch_warnings():
        # Every DDP rank validates on all windows, so the epoch values need no sync_dist.
        warnings.filterwarnings("ignore", message=_SYNC_DIST_WARNING)
        # The checkpoints live in the artifact folder, which the run store owns and has written.
        warnings.filterwarnings("ignore", message=CHECKPOINT_DIR_WARNING)
        trainer.fit(module, datamodule=data, ckpt_path=ckpt_path)
    train_seconds = time.perf_counter() - started - data_seconds
    if not writes_stage_files(trainer):
        log.info("VAE training done on rank %d after %d steps; rank 0 evaluates the model and "
                 "writes the results", trainer.global_rank, trainer.global_step)  # fmt: skip
        return {"global_step": int(trainer.global_step), "train_seconds": train_seconds}

    chosen = _load_weights(module, out_dir)
    metrics = _evaluate(module, cfg, clips, train_windows, eval_cfg)
    metrics["checkpoint"] = None if chosen is None else chosen.name
    metrics["data_seconds"] = data_seconds
    metrics["train_seconds"] = train_seconds
    metrics["eval_seconds"] = time.perf_counter() - started - data_seconds - train_seconds
    metrics["global_step"] = int(trainer.global_step)
    (out_dir / "metrics.json").write_text(json.dumps(metrics, indent=2))
    table = format_table(metrics["splits"])
    (out_dir / "metrics.md").write_text(table + "\n")
    log.info("VAE reconstruction on held-out motion (%s):\n%s", out_dir, table)
    metrics["optimized_metric"] = metrics["splits"][eval_cfg["splits"][-1]]["vae"]["mpjpe"]
    return metrics
