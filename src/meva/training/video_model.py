"""The video model's config and file: checking ``model``, building MEVA or VIBE from it, and
``model.pt``, the file the video stage exports and the eval stage rebuilds the model from.

:func:`check_model_config` rejects ``model`` keys no model reads (naming them) before any work;
:func:`build_video_model` builds the network a resolved ``model`` config describes, for given
feature size, body and (MEVA only) VAE; :func:`load_pretrained_vae` takes that VAE from a ``vae``
stage checkpoint, checked against ``vae.model``.

``model.pt`` (:func:`save_video_model`, :func:`load_video_model`) holds the selected weights with
what rebuilding them needs: the resolved ``model``, ``vae.model`` (None for VIBE) and ``body``
configs, the feature size, which checkpoint was selected and its validation metrics. It is a
plain ``torch.save`` dictionary read with ``weights_only=True``, tagged ``format`` =
``meva-video-model/2``; a file of another format is refused.
"""

from __future__ import annotations

import inspect
import logging
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import torch

from meva.geometry.body import BodyModel
from meva.models.meva import MEVA, MOTION_CODES, build_meva
from meva.models.regressor import IterativeRegressor
from meva.models.temporal import TemporalEncoder
from meva.models.vae import MotionVAE
from meva.models.vibe import VIBE, MotionDiscriminator, build_vibe
from meva.store import atomic_write
from meva.training.vae_module import check_checkpoint_architecture, checkpoint_hparams
from meva.training.video_losses import VideoLoss

__all__ = [
    "MODEL_FILE",
    "MODEL_KEYS",
    "TRAINING_KEYS",
    "build_video_model",
    "check_model_config",
    "load_pretrained_vae",
    "load_video_model",
    "save_video_model",
]

log = logging.getLogger(__name__)

MODEL_FILE = "model.pt"
_MODEL_FORMAT = "meva-video-model/2"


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
                                  "init_mlp_hidden", "latent_init", "motion_code",
                                  "code_projection"},
    "vibe": _SHARED_MODEL_KEYS | {"discriminator"},
}  # fmt: skip
# model.latent_init (absent = "none", the paper): "vae_mu" gives E_motion's code a fixed
# per-dimension shift and scale so that at the start of training the codes of the training windows
# have the mean and spread of the frozen VAE's μ of those windows (issue #20).
LATENT_INITS = ("none", "vae_mu")
# model.motion_code (absent = "e_motion", the paper): "vae_encoder" reads the motion code as the
# frozen VAE encoder's μ of per-frame coarse poses, "vae_encoder_tuned" the same with the encoder
# trained on (meva.models.meva; issue #20). model.code_projection (absent = off): {steps, lr,
# train_steps, validation_steps} of MEVA.project_code, which refines that μ until the decoded
# joints fit the coarse poses' joints (train_steps: the steps in training mode, validation_steps:
# in the video stage's checkpoint-selection passes; each absent = steps).
# model.training.lr_schedule (absent = "plateau", the paper's ReduceLROnPlateau on validation
# PA-MPJPE): "cosine" anneals the learning rate per step from lr to 0 over epochs ×
# iters_per_epoch steps, the quickstart's short budget (issue #29).
TRAINING_KEYS = frozenset({
    "lr", "weight_decay", "batch_size", "iters_per_epoch", "epochs", "lr_patience", "lr_factor",
    "lr_schedule",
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
    optional = {"discriminator", "latent_init", "motion_code", "code_projection"}
    missing = MODEL_KEYS[name] - keys - optional
    latent_init = model_cfg.get("latent_init", "none")
    if latent_init not in LATENT_INITS:
        raise ValueError(f"model.latent_init: expected one of {LATENT_INITS}, got {latent_init!r}")
    if latent_init != "none" and not model_cfg.get("pretrained_vae", False):
        raise ValueError(f"model.latent_init={latent_init!r} places E_motion's codes on the "
                         "pretrained VAE's μ: it needs model.pretrained_vae=true")  # fmt: skip
    motion_code = model_cfg.get("motion_code", "e_motion")
    if motion_code not in MOTION_CODES:
        raise ValueError(f"model.motion_code: expected one of {MOTION_CODES}, got {motion_code!r}")
    if motion_code != "e_motion" and (
        latent_init != "none" or not model_cfg.get("pretrained_vae", False)
    ):
        raise ValueError(f"model.motion_code={motion_code} reads the code from the pretrained "
                         "VAE's encoder: it needs model.pretrained_vae=true and no "
                         f"model.latent_init (got {latent_init!r})")  # fmt: skip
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
    extra = ("w_motion_disc", "w_latent", "w_vme_motion", "w_coarse")  # the training module's
    loss = {k: v for k, v in model_cfg["loss"].items() if k not in extra}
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
            code_affine=model_cfg.get("latent_init", "none") != "none",
            motion_code=model_cfg.get("motion_code", "e_motion"),
            code_projection=model_cfg.get("code_projection"),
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


# ----------------------------------------------------------------------------------------------
# model.pt


def save_video_model(
    path: Path,
    model: MEVA | VIBE,
    model_cfg: Mapping[str, Any],
    vae_cfg: Mapping[str, Any] | None,
    body_cfg: Mapping[str, Any],
    feature_dim: int,
    selected: str,
    val_metrics: Mapping[str, float],
    released: Mapping[str, Any] | None = None,
) -> None:
    """Write ``model``'s weights, what rebuilding them needs (the resolved ``model``,
    ``vae.model`` and ``body`` configs, the feature size) and which checkpoint was ``selected``
    with its validation metrics, atomically. ``released`` (kind, file name, SHA-256) marks a
    model imported from the authors' released checkpoint (:mod:`meva.released.stage`), which
    has no validation metrics."""
    payload = {
        "format": _MODEL_FORMAT,
        "model": dict(model_cfg),
        "vae": None if vae_cfg is None else dict(vae_cfg),
        "body": dict(body_cfg),
        "feature_dim": int(feature_dim),
        "selected": selected,
        "val_metrics": {k: float(v) for k, v in val_metrics.items()},
        "released": None if released is None else dict(released),
        "state_dict": {k: v.detach().cpu() for k, v in model.state_dict().items()},
    }
    with atomic_write(path) as stream:
        torch.save(payload, stream)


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
