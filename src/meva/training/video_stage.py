"""The ``video`` and ``eval`` stages: train a video model (MEVA, VIBE, an ablation), then score it.

:func:`run_video_stage` reads ``cfg.video`` (data), ``cfg.motion`` and ``cfg.body`` (what the
simulated benchmark films, and the body the model poses), ``cfg.model`` (architecture, losses,
training recipe), ``cfg.vae.model`` (the VAE MEVA builds on), ``cfg.trainer`` (Lightning flags)
and ``cfg.seed``, and writes into ``out_dir``:

- ``checkpoints/last.ckpt`` and ``checkpoints/best.ckpt`` (lowest validation PA-MPJPE: model
  selection on the **validation** split only);
- ``model.pt``: the selected weights with the configs needed to rebuild the model (what ``eval``
  reads; loaded with ``weights_only=True``);
- ``logs/`` (CSV) and ``tb/`` (TensorBoard); ``metrics.json`` (what the function returns).

Validation uses the original trainer's scheme, independent of ``cfg.eval`` (so changing the
evaluation protocol never retrains): non-overlapping windows of ``model.seqlen`` frames (the
last one end-aligned), common-14 joints, hips-midpoint pelvis, valid mask on, no post-filter.

The **mean shape and camera** that initialise the regressor (and VIBE's mean pose) come from the
training split (:func:`training_mean_parameters`), since SPIN's ``smpl_mean_params.npz`` is not
available: the mean of the SMPL-labelled frames' betas, the mean of per-frame least-squares
weak-perspective cameras fitted to the labelled 2D keypoints, and per joint the chordal mean of
the labelled rotations.

:func:`run_eval_stage` rebuilds the model from ``model.pt`` and evaluates every test dataset
(``cfg.video.splits.test``: ``wild`` and ``studio`` on the simulated benchmark) through the
protocol ``cfg.eval`` (windows, seams, post-filter, valid mask): MPJPE, PA-MPJPE, ACC-ERR, …, PVE
where the test set has SMPL labels, and MPJPE on frames with an occluded joint where the data
marks occlusion. It writes ``metrics.json`` (with each test set's frame and sequence ``counts``),
``metrics.md``, ``per_sequence.json``, ``per_frame.npz`` (per-frame curves) and, for MEVA,
``coarse_fine.npz`` (ground truth, coarse VME and refined joints): the arrays the report's
figures read (:func:`run_eval_stage`).

Bad input fails before any training: MEVA without a VAE artifact (``FileNotFoundError`` saying to
run ``stage=vae``), a VAE checkpoint of another architecture, a window longer than the VAE's,
features of different sizes across splits, or an evaluation window the model cannot run.
"""

from __future__ import annotations

import inspect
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
from omegaconf import DictConfig, OmegaConf
from torch.utils.data import DataLoader, DistributedSampler, Sampler

from meva.evaluation.filters import RotationFilter
from meva.evaluation.protocol import EvalSequence, Protocol, evaluate
from meva.geometry.body import BodyModel, build_body_model
from meva.geometry.rotations import aa_to_rotmat, rot6d_to_aa, rot6d_to_rotmat, rotmat_to_rot6d
from meva.models.meva import MEVA, build_meva
from meva.models.regressor import IterativeRegressor
from meva.models.temporal import TemporalEncoder
from meva.models.vae import MotionVAE
from meva.models.vibe import VIBE, MotionDiscriminator, build_vibe
from meva.training.distributed import is_follower, writes_stage_files
from meva.training.vae_module import check_checkpoint_architecture, checkpoint_hparams
from meva.training.video_losses import VideoLoss
from meva.training.video_module import (
    SequenceDataset,
    VideoLitModule,
    predict_sequence,
    sequence_outputs,
)
from meva.video.camera import fit_weak_perspective
from meva.video.dataset import (
    VideoDatasetPart,
    VideoSequence,
    collate_windows,
    mixed_training_set,
    video_split,
)

__all__ = [
    "COARSE_FINE_FILE",
    "MODEL_FILE",
    "MODEL_KEYS",
    "PER_FRAME_FILE",
    "TRAINING_KEYS",
    "build_video_model",
    "check_model_config",
    "evaluate_sequences",
    "load_pretrained_vae",
    "load_video_model",
    "run_eval_stage",
    "run_video_stage",
    "training_mean_parameters",
]

log = logging.getLogger(__name__)

MODEL_FILE = "model.pt"
PER_FRAME_FILE = "per_frame.npz"  # meva.report.figures reads both files (same names there)
COARSE_FINE_FILE = "coarse_fine.npz"
_PER_FRAME_CURVES = ("accel_error", "mpjpe")
_MODEL_FORMAT = "meva-video-model/2"
_TRAINER_KEYS_OWNED = ("max_epochs", "max_steps", "callbacks", "logger", "default_root_dir",
                       "check_val_every_n_epoch", "reload_dataloaders_every_n_epochs",
                       "gradient_clip_val")  # fmt: skip
_MEAN_CAMERA_FRAMES = 20000  # frames sampled (evenly) to fit the mean camera


def _plain(cfg: Any) -> Any:
    return OmegaConf.to_container(cfg, resolve=True) if OmegaConf.is_config(cfg) else cfg


def _write_text(path: Path, text: str) -> None:
    """Write atomically (temp file in the same folder, then rename): readers never see half."""
    tmp = path.with_name(f".{path.name}.tmp")
    tmp.write_text(text)
    tmp.replace(path)


def _write_npz(path: Path, arrays: Mapping[str, np.ndarray]) -> None:
    """Write ``arrays`` as a compressed npz, atomically (as :func:`_write_text`)."""
    tmp = path.with_name(f".{path.name}.tmp")
    with tmp.open("wb") as stream:
        np.savez_compressed(stream, **arrays)
    tmp.replace(path)


# ----------------------------------------------------------------------------------------------
# Building the model


def load_pretrained_vae(
    path: str | Path | None, vae_model_cfg: Mapping[str, Any]
) -> tuple[MotionVAE, dict[str, Any]]:
    """The VAE of a ``vae`` stage checkpoint (``best.ckpt``), checked against ``vae.model``, and
    the constructor arguments it was built with."""
    hint = (
        "MEVA builds on a trained motion VAE: run `python src/run.py stage=vae` (with the same "
        "vae/motion/augment config) first, or train the decoder from scratch with "
        "+ablation=no_pretrained_vae"
    )
    if path is None:
        raise FileNotFoundError(f"no VAE artifact was given to the video stage; {hint}")
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"VAE checkpoint {path} does not exist; {hint}")
    hp = checkpoint_hparams(str(path), where="VAE checkpoint")
    check_checkpoint_architecture(str(path), dict(vae_model_cfg))
    built = dict(hp["model"])
    if int(built.get("window", 90)) != int(vae_model_cfg["window"]):
        raise ValueError(
            f"VAE checkpoint {path} has window {built.get('window')}, the config asks for "
            f"vae.model.window={vae_model_cfg['window']}; run `python src/run.py stage=vae` "
            "with this config"
        )
    vae = MotionVAE(**built)
    state = torch.load(path, map_location="cpu", weights_only=True)["state_dict"]
    vae_state = {k[len("vae.") :]: v for k, v in state.items() if k.startswith("vae.")}
    if not vae_state:
        raise ValueError(f"VAE checkpoint {path}: no 'vae.*' weights in its state_dict")
    vae.load_state_dict(vae_state)
    log.info("Loaded the pretrained VAE from %s (window %d, latent %d, %s first frame)",
             path, vae.window, vae.latent_dim, vae.initial_frame)  # fmt: skip
    return vae, built


_SHARED_MODEL_KEYS = frozenset({"name", "seqlen", "encoder", "regressor", "loss", "training"})
MODEL_KEYS: Mapping[str, frozenset[str]] = {
    "meva": _SHARED_MODEL_KEYS | {"use_ste", "use_mrr", "pretrained_vae", "motion_encoder",
                                  "init_mlp_hidden"},
    "vibe": _SHARED_MODEL_KEYS | {"discriminator"},
}  # fmt: skip
TRAINING_KEYS = frozenset({
    "lr", "weight_decay", "batch_size", "iters_per_epoch", "epochs", "lr_patience", "lr_factor",
    "grad_clip_norm", "num_workers", "eval_chunk_size", "val_every_n_epochs", "disc_lr",
    "disc_weight_decay",
})  # fmt: skip


def _check_block(block: str, values: Mapping[str, Any], cls: type, filled: set[str]) -> None:
    """A TypeError naming ``model.<block>``'s keys that ``cls`` does not take (or that the
    builder fills in from the data and the VAE)."""
    taken = set(inspect.signature(cls).parameters) - filled
    wrong = sorted(set(values) - taken)
    if wrong:
        raise TypeError(
            f"model.{block}: unexpected key(s) {wrong} for {cls.__name__}; it takes {sorted(taken)}"
        )


def check_model_config(model_cfg: Mapping[str, Any]) -> None:
    """Reject keys of ``model`` (and ``model.training``) that no model reads, naming them; keys
    of the other model (e.g. MEVA's ``init_mlp_hidden`` set by a preset, under VIBE) are logged
    as unused. The nested blocks are checked by the constructors they are passed to."""
    name = model_cfg.get("name")
    if name not in MODEL_KEYS:
        raise ValueError(f"model.name: expected one of {sorted(MODEL_KEYS)}, got {name!r}")
    keys = set(model_cfg)
    unknown = keys - set().union(*MODEL_KEYS.values())
    if unknown:
        raise ValueError(
            f"model: unknown key(s) {sorted(unknown)}; expected {sorted(MODEL_KEYS[name])}"
        )
    missing = MODEL_KEYS[name] - keys - {"discriminator"}
    if missing:
        raise ValueError(f"model={name}: missing key(s) {sorted(missing)}")
    other = keys - MODEL_KEYS[name]
    if other:
        log.info("model.%s: not used by model=%s", ", model.".join(sorted(other)), name)
    blocks = [
        ("encoder", TemporalEncoder, {"input_dim", "output_dim"}),
        ("regressor", IterativeRegressor, {"feature_dim", "pose_dim", "refine_pose"}),
    ]
    if name == "meva":
        blocks.append(("motion_encoder", TemporalEncoder, {"input_dim", "output_dim"}))
    elif model_cfg.get("discriminator") is not None:
        disc = {k: v for k, v in model_cfg["discriminator"].items() if k != "enabled"}
        _check_block("discriminator", disc, MotionDiscriminator, set())
    for block, cls, filled in blocks:
        _check_block(block, model_cfg[block], cls, filled)
    loss = {k: v for k, v in model_cfg["loss"].items() if k != "w_motion_disc"}
    _check_block("loss", loss, VideoLoss, set())
    training = set(model_cfg["training"])
    if training - TRAINING_KEYS:
        raise ValueError(
            f"model.training: unknown key(s) {sorted(training - TRAINING_KEYS)}; expected "
            f"{sorted(TRAINING_KEYS)}"
        )


def build_video_model(
    model_cfg: Mapping[str, Any], feature_dim: int, body: BodyModel, vae: MotionVAE | None
) -> MEVA | VIBE:
    """The network ``model_cfg`` (the resolved ``model`` config) describes, for ``feature_dim``
    features; ``vae`` is MEVA's (pretrained or fresh) and must be None for VIBE."""
    check_model_config(model_cfg)
    name = model_cfg["name"]
    if name == "meva":
        if vae is None:
            raise ValueError("model=meva needs a VAE (pretrained or fresh); got None")
        return build_meva(
            feature_dim=feature_dim, vae=vae, body=body, seqlen=int(model_cfg["seqlen"]),
            use_ste=bool(model_cfg["use_ste"]), use_mrr=bool(model_cfg["use_mrr"]),
            pretrained_vae=bool(model_cfg["pretrained_vae"]), encoder=dict(model_cfg["encoder"]),
            motion_encoder=dict(model_cfg["motion_encoder"]),
            regressor=dict(model_cfg["regressor"]),
            init_mlp_hidden=int(model_cfg["init_mlp_hidden"]),
        )  # fmt: skip
    if name == "vibe":
        if vae is not None:
            raise ValueError("model=vibe has no VAE; got one")
        disc = model_cfg.get("discriminator")
        return build_vibe(
            feature_dim=feature_dim, body=body, seqlen=int(model_cfg["seqlen"]),
            encoder=dict(model_cfg["encoder"]), regressor=dict(model_cfg["regressor"]),
            discriminator=None if disc is None else dict(disc),
        )  # fmt: skip
    raise ValueError(f"model.name: expected 'meva' or 'vibe', got {name!r}")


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
    vae_model = dict(_plain(cfg.vae.model))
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
    from meva.motion.corpus import load_corpus
    from meva.motion.windows import MotionWindows

    clips = load_corpus(_plain(cfg.motion), "train", cfg.paths.get("cache_dir"))
    return MotionWindows(clips, window=seqlen, epoch_size=epoch_size, seed=int(cfg.seed))


# ----------------------------------------------------------------------------------------------
# Evaluation shared by validation summaries and the eval stage


def validation_protocol(seqlen: int, fps: float = 30.0) -> Protocol:
    """The original trainer's validation: non-overlapping windows of ``seqlen``, common-14."""
    return Protocol(window=seqlen, overlap=0, seam="none", fps=fps)


def _coarse_joints(
    body: BodyModel, stitched: Mapping[str, torch.Tensor], post: RotationFilter | None
) -> torch.Tensor:
    """MEVA's coarse VME motion of one sequence as common-14 joints (N, 14, 3), metres: the
    stitched ``vme_pose_6d`` posed with the final output's stitched shape (VME has no shape of
    its own) after the same rotation post-filter as the final output."""
    rotmat = rot6d_to_rotmat(stitched["vme_pose_6d"].reshape(-1, 24, 6))
    if post is not None:
        rotmat = post(rotmat)
    return body.common14(rotmat, stitched["shape"])


def _scored_gt(seq: VideoSequence, protocol: Protocol) -> np.ndarray:
    """Ground-truth common-14 joints (T, 14, 3) float32, NaN on frames the protocol excludes."""
    gt = np.array(seq.joints3d, dtype=np.float32)
    if protocol.use_valid_mask:
        gt[~np.asarray(seq.valid, dtype=bool)] = np.nan
    return gt


def _per_frame(curves: Mapping[str, np.ndarray], frames: int) -> dict[str, np.ndarray]:
    """The ``accel_error`` (T−2,) and ``mpjpe`` (T,) curves of one sequence; all-NaN when the
    protocol kept none of its frames (``evaluate`` gives such a sequence no curves)."""
    lengths = {"accel_error": max(frames - 2, 0), "mpjpe": frames}
    return {k: np.asarray(curves[k]) if k in curves else np.full(lengths[k], np.nan)
            for k in _PER_FRAME_CURVES}  # fmt: skip


def evaluate_sequences(
    model: MEVA | VIBE,
    sequences: Sequence[VideoSequence],
    protocol: Protocol,
    chunk_size: int = 32,
    progress: bool = False,
    coarse: bool = False,
) -> dict[str, Any]:
    """Run ``model`` (eval mode) over whole ``sequences`` under ``protocol`` (windows, seams,
    post-filter) and score them. Returns ``metrics`` (MPJPE, PA-MPJPE, ACC-ERR, …; ``pve`` when
    every sequence has SMPL labels; ``mpjpe_occluded`` when the data marks occlusion), the
    per-sequence values, ``n_frames`` (evaluated frames), ``n_sequences``, the protocol ``card``
    and ``per_frame``: per sequence its ``accel_error`` (T−2,) and ``mpjpe`` (T,) curves of
    :func:`meva.evaluation.evaluate` (protocol units, NaN where a term or frame was excluded).

    Sequences are named ``<dataset>/<sequence>`` throughout. With ``coarse`` (MEVA only) the
    result also has ``coarse_fine``: per sequence with common-14 labels ``gt_joints``
    (NaN on excluded frames), ``vme_joints`` (:func:`_coarse_joints`: stitched like the output)
    and ``mrr_joints`` (the final output, the joints scored under ``joint_set=common14``), each
    (T, 14, 3) float32 in metres."""
    if protocol.joint_set not in ("common14", "smpl24"):
        raise ValueError(
            f"eval.joint_set={protocol.joint_set!r}: the video models are scored on common14 or "
            "smpl24 (the simulated and VIBE-format test sets store those joints)"
        )
    if coarse and not isinstance(model, MEVA):
        raise ValueError(f"coarse=True: only MEVA has a coarse VME motion, not "
                         f"{type(model).__name__}")  # fmt: skip
    key = "joints3d" if protocol.joint_set == "common14" else "joints3d_smpl24"
    with_verts = all(s.pose is not None and s.betas is not None for s in sequences)
    post = protocol.make_post_filter() if protocol.post_filter != "none" else None
    body = model.body
    model.eval()
    evaluated, occluded, coarse_fine, frames = [], {}, {}, {}
    from tqdm import tqdm

    for seq in tqdm(sequences, desc="evaluate", unit="seq", disable=None if progress else True):
        gt = getattr(seq, key)
        if gt is None:
            raise ValueError(f"sequence {seq.dataset}/{seq.name}: no {key} labels to score")
        name = f"{seq.dataset}/{seq.name}"
        features = torch.from_numpy(np.ascontiguousarray(seq.features, dtype=np.float32))
        with torch.no_grad():
            stitched = predict_sequence(model, features, protocol.window, protocol.overlap,
                                        protocol.seam, chunk_size,
                                        extra=("vme_pose_6d",) if coarse else ())  # fmt: skip
            out = sequence_outputs(body, stitched, post, with_vertices=with_verts)
            gt_verts = None
            if with_verts:
                pose = torch.from_numpy(np.asarray(seq.pose, dtype=np.float32)).reshape(-1, 24, 3)
                gt_verts = body(pose, torch.from_numpy(np.asarray(seq.betas, dtype=np.float32)))
                gt_verts = gt_verts.vertices
            if coarse and seq.joints3d is not None:
                coarse_fine[name] = {"gt_joints": _scored_gt(seq, protocol),
                                     "vme_joints": _coarse_joints(body, stitched, post).numpy(),
                                     "mrr_joints": out["joints3d"].numpy()}  # fmt: skip
        evaluated.append(EvalSequence(
            name=name, pred_joints=out[key], gt_joints=np.asarray(gt),
            pred_verts=out.get("vertices"), gt_verts=gt_verts, valid=np.asarray(seq.valid),
        ))  # fmt: skip
        frames[name] = seq.num_frames
        if seq.occluded is not None:
            occluded[name] = np.asarray(seq.occluded).any(axis=1)
    result = evaluate(evaluated, protocol)
    metrics = dict(result.metrics)
    if occluded:
        errors = [result.per_frame[name]["mpjpe"][mask] for name, mask in occluded.items()]
        errors = np.concatenate(errors)
        errors = errors[~np.isnan(errors)]
        metrics["mpjpe_occluded"] = float(errors.mean()) if errors.size else float("nan")
        metrics["n_occluded_frames"] = int(errors.size)
    summary = {
        "metrics": metrics,
        "per_sequence": {k: dict(v) for k, v in result.per_sequence.items()},
        "per_frame": {k: _per_frame(result.per_frame[k], n) for k, n in frames.items()},
        "n_frames": result.n_frames,
        "n_sequences": result.n_sequences,
        "card": result.card,
        "pve": "computed" if with_verts else "not computed: some sequences have no SMPL labels",
    }
    if coarse:
        summary["coarse_fine"] = coarse_fine
    return summary


# ----------------------------------------------------------------------------------------------
# The video stage


def _trainer(cfg: DictConfig, out_dir: Path, training: Mapping[str, Any]) -> lightning.Trainer:
    trainer_cfg = dict(_plain(cfg.trainer))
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
        max_epochs=int(training["epochs"]),
        check_val_every_n_epoch=int(training["val_every_n_epochs"]),
        reload_dataloaders_every_n_epochs=1,
        use_distributed_sampler=False,  # _VideoData deals the training batches out itself
        callbacks=callbacks,
        logger=loggers,
        default_root_dir=out_dir,
    )


def _check_training(training: Mapping[str, Any], seqlen: int, video_seqlen: int | None) -> None:
    for key in ("epochs", "iters_per_epoch", "batch_size", "val_every_n_epochs"):
        value = training[key]
        if not isinstance(value, int) or isinstance(value, bool) or value < 1:
            raise ValueError(f"model.training.{key}: expected a positive integer, got {value!r}")
    if training["epochs"] % training["val_every_n_epochs"]:
        raise ValueError(
            f"model.training.epochs={training['epochs']} must be a multiple of "
            f"val_every_n_epochs={training['val_every_n_epochs']} so the last epoch is validated"
        )
    if video_seqlen is not None and video_seqlen != seqlen:
        log.info(
            "Training windows follow model.seqlen=%d <model.seqlen> (video.seqlen=%d is the "
            "data config's standalone default; the video stage does not read it)",
            seqlen,
            video_seqlen,
        )


def _export(
    module: VideoLitModule,
    cfg: DictConfig,
    vae_cfg: dict[str, Any] | None,
    feature_dim: int,
    path: Path,
    selected: str,
    val: dict[str, float],
) -> None:
    """Write the selected weights, what rebuilding them needs and their validation metrics
    (``model.pt``, atomically)."""
    model = module.model
    payload = {
        "format": _MODEL_FORMAT,
        "model": _plain(cfg.model),
        "vae": vae_cfg,
        "body": _plain(cfg.body),
        "feature_dim": int(feature_dim),
        "selected": selected,
        "val_metrics": {k: float(v) for k, v in val.items()},
        "state_dict": {k: v.detach().cpu() for k, v in model.state_dict().items()},
    }
    tmp = path.with_name(f".{path.name}.tmp")
    torch.save(payload, tmp)
    tmp.replace(path)


def run_video_stage(
    cfg: DictConfig, out_dir: str | Path, resume: bool, vae_checkpoint: str | Path | None
) -> dict[str, Any]:
    """Train the video model ``cfg.model`` describes on ``cfg.video``; see the module docstring.

    ``vae_checkpoint`` is the ``vae`` artifact's ``best.ckpt`` (MEVA with ``pretrained_vae``;
    ignored otherwise). ``resume=True`` continues from ``checkpoints/last.ckpt`` when present.
    Returns the selected checkpoint's validation metrics and the training statistics.
    """
    warnings.filterwarnings("ignore", message=r".*LeafSpec.*", category=FutureWarning)
    out_dir = Path(out_dir)
    if not is_follower():  # a DDP follower trains in rank 0's folder and creates nothing
        out_dir.mkdir(parents=True, exist_ok=True)
    model_cfg = _plain(cfg.model)
    check_model_config(model_cfg)
    training = model_cfg["training"]
    seqlen = int(model_cfg["seqlen"])
    _check_training(training, seqlen, cfg.video.get("seqlen"))
    lightning.seed_everything(int(cfg.seed), workers=True, verbose=False)
    started = time.perf_counter()

    vae, vae_cfg = _vae_for(cfg, vae_checkpoint)  # first: a missing VAE artifact fails fast
    body = build_body_model(**_plain(cfg.body))
    splits = {split: video_split(cfg, split) for split in ("train", "val")}
    feature_dim = _feature_dim(splits)
    val_sequences = [s for s in _sequences(splits["val"]) if s.has_3d]
    model = build_video_model(model_cfg, feature_dim, body, vae)
    if isinstance(model, MEVA) and not model.pretrained_vae and model.vae.normalize:
        _vae_normalization(model.vae, splits["train"], float(cfg.vae.train.normalize_min_std))
    _set_means(model, training_mean_parameters(splits["train"], body))
    loss_cfg = dict(model_cfg["loss"])
    w_motion_disc = float(loss_cfg.pop("w_motion_disc", 0.5))
    module = VideoLitModule(
        model=model, loss=VideoLoss(**loss_cfg), protocol=validation_protocol(seqlen),
        lr=training["lr"], weight_decay=training["weight_decay"],
        lr_patience=training["lr_patience"], lr_factor=training["lr_factor"],
        grad_clip_norm=training["grad_clip_norm"], eval_chunk_size=training["eval_chunk_size"],
        val_every_n_epochs=training["val_every_n_epochs"], w_motion_disc=w_motion_disc,
        disc_lr=training.get("disc_lr", 1e-4),
        disc_weight_decay=training.get("disc_weight_decay", 1e-4),
    )  # fmt: skip
    motion = None
    if module.discriminator is not None:
        motion = _motion_windows(cfg, seqlen, training["iters_per_epoch"] * training["batch_size"])
    data = _VideoData(splits["train"], val_sequences, seqlen, training["batch_size"],
                      float(cfg.video.data_2d_ratio), training["iters_per_epoch"], int(cfg.seed),
                      bool(cfg.video.get("tail_window", True)), training["num_workers"],
                      motion)  # fmt: skip
    trainer = _trainer(cfg, out_dir, training)
    last = out_dir / "checkpoints" / "last.ckpt"
    ckpt_path = str(last) if resume and last.is_file() else None
    trainable = sum(p.numel() for p in module.generator_parameters())
    log.info("Video model <model=%s> %s: %.2f M trainable parameters, %d-d features, windows of "
             "%d, %d epochs x %d iterations x %d windows, %s", model_cfg["name"],
             type(model).__name__, trainable / 1e6, feature_dim, seqlen, training["epochs"],
             training["iters_per_epoch"], training["batch_size"],
             "resuming from last.ckpt" if ckpt_path else "from scratch")  # fmt: skip
    data_seconds = time.perf_counter() - started
    with warnings.catch_warnings():
        # A pretrained VAE is frozen in eval mode on purpose (MEVA.train keeps it there).
        warnings.filterwarnings("ignore", message=r"Found \d+ module\(s\) in eval mode")
        # Every DDP rank validates on all sequences, so the epoch values need no sync_dist.
        warnings.filterwarnings("ignore", message=r"It is recommended to use `self.log\(.*sync_")
        trainer.fit(module, datamodule=data, ckpt_path=ckpt_path)
    train_seconds = time.perf_counter() - started - data_seconds
    if not writes_stage_files(trainer):
        log.info("Video training done on rank %d after %d steps; rank 0 evaluates the selected "
                 "checkpoint and exports %s", trainer.global_rank, trainer.global_step,
                 MODEL_FILE)  # fmt: skip
        return {"global_step": int(trainer.global_step), "train_seconds": train_seconds}

    best = out_dir / "checkpoints" / "best.ckpt"
    chosen = best if best.is_file() else last
    if not chosen.is_file():
        raise RuntimeError(f"video stage: training wrote no checkpoint under {out_dir}")
    state = torch.load(chosen, map_location="cpu", weights_only=True)
    module.load_state_dict(state["state_dict"])
    selected = f"checkpoints/{chosen.name} (epoch {state['epoch']})"
    val = evaluate_sequences(model, val_sequences, validation_protocol(seqlen),
                             training["eval_chunk_size"])  # fmt: skip
    _export(module, cfg, vae_cfg, feature_dim, out_dir / MODEL_FILE, selected, val["metrics"])
    frames = module.batches_this_session * training["batch_size"] * seqlen * trainer.world_size
    metrics = {
        "model": model_cfg["name"],
        "selected": selected,
        "checkpoint": MODEL_FILE,
        "val": val["metrics"],
        "val_card": val["card"],
        "global_step": int(trainer.global_step),
        "epochs": int(trainer.current_epoch),
        "trainable_parameters": int(trainable),
        "feature_dim": int(feature_dim),
        "data_seconds": data_seconds,
        "train_seconds": train_seconds,
        "train_frames_per_s": frames / train_seconds if train_seconds > 0 else float("nan"),
        "optimized_metric": val["metrics"]["pa_mpjpe"],
    }
    _write_text(out_dir / "metrics.json", json.dumps(metrics, indent=2))
    log.info("Video stage done: selected %s, validation MPJPE %.1f / PA-MPJPE %.1f / ACC-ERR "
             "%.2f", selected, val["metrics"]["mpjpe"], val["metrics"]["pa_mpjpe"],
             val["metrics"]["accel_error"])  # fmt: skip
    return metrics


# ----------------------------------------------------------------------------------------------
# The eval stage


def load_video_model(path: str | Path, body: BodyModel) -> tuple[MEVA | VIBE, dict[str, Any]]:
    """Rebuild a model exported by the video stage (``model.pt``); returns it and its metadata."""
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(
            f"video model {path} does not exist; run `python src/run.py stage=video` first"
        )
    try:
        payload = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as err:  # any unpickling failure means a bad file
        raise ValueError(f"video model {path}: not a readable model file ({err})") from err
    if not isinstance(payload, dict) or payload.get("format") != _MODEL_FORMAT:
        raise ValueError(f"video model {path}: not a {_MODEL_FORMAT} file (wrong or old format)")
    vae = MotionVAE(**payload["vae"]) if payload["vae"] is not None else None
    model = build_video_model(payload["model"], int(payload["feature_dim"]), body, vae)
    model.load_state_dict(payload["state_dict"])
    model.eval()
    meta = {k: v for k, v in payload.items() if k != "state_dict"}
    return model, meta


def _max_window(model: MEVA | VIBE) -> int | None:
    return model.vae.window if isinstance(model, MEVA) else None


def _write_eval_arrays(out_dir: Path, results: Mapping[str, Mapping[str, Any]]) -> None:
    """``per_frame.npz`` and, when the results have them, ``coarse_fine.npz`` (keys
    ``<test set>/<dataset>/<sequence>/<array>``); a stale ``coarse_fine.npz`` is removed."""
    _write_npz(out_dir / PER_FRAME_FILE, {
        f"{test}/{name}/{curve}": values for test, r in results.items()
        for name, curves in r["per_frame"].items() for curve, values in curves.items()
    })  # fmt: skip
    coarse = {f"{test}/{name}/{part}": joints for test, r in results.items()
              for name, parts in r.get("coarse_fine", {}).items()
              for part, joints in parts.items()}  # fmt: skip
    if coarse:
        _write_npz(out_dir / COARSE_FINE_FILE, coarse)
    else:
        (out_dir / COARSE_FINE_FILE).unlink(missing_ok=True)


def _coarse_for(model: MEVA | VIBE) -> bool:
    """Whether the eval stage writes ``coarse_fine.npz`` for ``model`` (MEVA only; logged)."""
    if not isinstance(model, MEVA):
        log.info("%s has no coarse VME motion: no %s", type(model).__name__, COARSE_FINE_FILE)
        return False
    if not model.use_mrr:
        log.info("MEVA without MRR <model.use_mrr=false>: the output pose is the VME pose, so "
                 "%s has vme_joints equal to mrr_joints", COARSE_FINE_FILE)  # fmt: skip
    return True


def run_eval_stage(
    cfg: DictConfig, out_dir: str | Path, video_checkpoint: str | Path
) -> dict[str, Any]:
    """Evaluate ``video_checkpoint`` (a video artifact's ``model.pt``) on every test dataset of
    ``cfg.video`` under the protocol ``cfg.eval``. Writes into ``out_dir``:

    - ``metrics.json`` (returned): ``test`` (per test set its metrics), ``counts`` (per test set
      ``n_frames``, the evaluated frames, and ``n_sequences``), ``protocol`` (the card),
      ``val``, ``model``, ``selected``, ``optimized_metric`` (the validation PA-MPJPE);
    - ``metrics.md`` (a table with the card) and ``per_sequence.json`` (per test set the
      per-sequence metrics and the card with the counts);
    - ``per_frame.npz``: for every test set and sequence ``<test set>/<dataset>/<sequence>/
      accel_error`` (T−2,) and ``.../mpjpe`` (T,), float64, the protocol's units, NaN where a
      term or frame was excluded (``EvalResult.per_frame``; the names are those of
      ``per_sequence.json``);
    - ``coarse_fine.npz``, MEVA only (VIBE has no coarse motion: not written, logged; for
      ``+ablation=vme_only`` it is written and ``vme_joints`` equal ``mrr_joints``):
      ``.../gt_joints``, ``.../vme_joints``, ``.../mrr_joints`` (T, 14, 3) float32 common-14
      joints in metres, for every sequence with common-14 labels (see
      :func:`evaluate_sequences`).
    """
    warnings.filterwarnings("ignore", message=r".*LeafSpec.*", category=FutureWarning)
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    body = build_body_model(**_plain(cfg.body))
    model, meta = load_video_model(video_checkpoint, body)
    if meta["body"] != _plain(cfg.body):
        raise ValueError(
            f"video model {video_checkpoint} was trained with body {meta['body']}, but the eval "
            f"config has body {_plain(cfg.body)}; evaluate with the training body"
        )
    protocol = Protocol.from_mapping(_plain(cfg.eval))
    if protocol.window != model.seqlen:
        log.warning("eval.window=%d differs from the window the model was trained on "
                    "(model.seqlen=%d)", protocol.window, model.seqlen)  # fmt: skip
    limit = _max_window(model)
    if limit is not None and protocol.window > limit:
        raise ValueError(
            f"eval.window={protocol.window} is longer than the model's VAE window W={limit}; "
            f"evaluate with eval.window ≤ {limit} (the default follows model.seqlen)"
        )
    test = video_split(cfg, "test")
    feature_dims = {s.feature_dim for s in _sequences(test)}
    if feature_dims != {int(meta["feature_dim"])}:
        raise ValueError(
            f"the test features are {sorted(feature_dims)}-d but the model was trained on "
            f"{meta['feature_dim']}-d features; evaluate on the video data it was trained for"
        )
    chunk = int(meta["model"]["training"]["eval_chunk_size"])
    coarse = _coarse_for(model)
    results: dict[str, Any] = {}
    for name, part in test.items():
        if not part.sequences:
            raise ValueError(f"test set {name!r} has no sequences")
        started = time.perf_counter()
        results[name] = evaluate_sequences(model, part.sequences, protocol, chunk, progress=True,
                                           coarse=coarse)  # fmt: skip
        results[name]["seconds"] = time.perf_counter() - started
        m = results[name]["metrics"]
        log.info("test %s: MPJPE %.1f, PA-MPJPE %.1f, ACC-ERR %.2f (%s)", name, m["mpjpe"],
                 m["pa_mpjpe"], m["accel_error"], results[name]["card"])  # fmt: skip
    counts = {k: {"n_frames": int(v["n_frames"]), "n_sequences": int(v["n_sequences"])}
              for k, v in results.items()}  # fmt: skip
    summary = {
        "model": meta["model"]["name"],
        "selected": meta["selected"],
        "protocol": protocol.card(),
        "test": {k: v["metrics"] for k, v in results.items()},
        "counts": counts,
        "val": meta["val_metrics"],
        # A sweep optimises the validation PA-MPJPE of the evaluated model, never a test number.
        "optimized_metric": meta["val_metrics"]["pa_mpjpe"],
    }
    _write_eval_arrays(out_dir, results)
    _write_text(out_dir / "per_sequence.json", json.dumps(
        {k: {"per_sequence": v["per_sequence"], "card": v["card"], "pve": v["pve"]}
         for k, v in results.items()}, indent=1))  # fmt: skip
    _write_text(out_dir / "metrics.md", format_eval_table(summary["test"], protocol.card()))
    _write_text(out_dir / "metrics.json", json.dumps(summary, indent=2))
    return summary


def format_eval_table(test: Mapping[str, Mapping[str, float]], card: str) -> str:
    """A Markdown table of the test metrics (one row per test set) with the protocol card."""
    columns = [("mpjpe", "MPJPE"), ("pa_mpjpe", "PA-MPJPE"), ("accel_error", "ACC-ERR"),
               ("pve", "PVE"), ("mpjpe_occluded", "MPJPE (occluded)")]  # fmt: skip
    shown = [(k, t) for k, t in columns if any(k in m for m in test.values())]
    lines = ["| test set | " + " | ".join(t for _, t in shown) + " |",
             "|---|" + "---|" * len(shown)]  # fmt: skip
    for name, m in test.items():
        cells = [f"{m[k]:.1f}" if k in m else "—" for k, _ in shown]
        lines.append(f"| {name} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + f"\n\n{card}\n"
