"""``released.checkpoint=PATH``: the authors' released MEVA or VIBE as a run-store artifact.

With ``released.checkpoint`` set, a run does not train: the ``released`` stage reads the file
(:func:`meva.released.files.read_released`), builds the project's model at its sizes with its
weights (:func:`meva.released.weights.build_released`) and writes it as the video stage does
(``model.pt``, read back by :func:`meva.training.video_model.load_video_model`). ``stage=eval``
and ``stage=predict`` then read that artifact instead of a trained ``video`` one. The stage's
key hashes the file's content (never its path), ``released.window``, the body and the model
blocks ``model.pt`` carries (name, losses, training), so a released model has one key wherever
the file lies.

The file's kind must be the run's model (``model=meva`` for a MEVA checkpoint, ``model=vibe``
for a VIBE one); ``released.vae`` beside a MEVA checkpoint must be that checkpoint's own VAE.
The window is the original's (MEVA 90, VIBE 16) unless ``released.window`` says otherwise, and the
run's ``model.seqlen`` (and so the default ``eval.window``) follows it (:func:`released_config`).
"""

from __future__ import annotations

import logging
from pathlib import Path
from typing import Any

from omegaconf import DictConfig, OmegaConf

from meva.plain_config import plain

__all__ = [
    "RELEASED_STAGES",
    "released_checkpoint",
    "released_config",
    "released_fingerprints",
    "run_released_stage",
]

log = logging.getLogger(__name__)

# The stages a released checkpoint serves (the others would train).
RELEASED_STAGES = ("all", "eval", "plan", "predict")


def released_checkpoint(cfg: DictConfig) -> str | None:
    """``released.checkpoint`` of ``cfg`` (None: off, or no ``released`` block)."""
    value = OmegaConf.select(cfg, "released.checkpoint", default=None)
    return None if value is None else str(value)


def released_fingerprints(cfg: DictConfig) -> dict[str, str]:
    """SHA-256 of ``released.checkpoint`` (and ``released.vae``) by content, for the stage key:
    the same file has one key under any name or folder."""
    from meva.released.files import file_sha256

    out = {}
    for name, key in (("released", "released.checkpoint"), ("released_vae", "released.vae")):
        value = OmegaConf.select(cfg, key, default=None)
        if value is None:
            continue
        if not Path(str(value)).is_file():
            raise FileNotFoundError(f"{key}={value}: no such file")
        out[name] = file_sha256(str(value))
    return out


def released_window(cfg: DictConfig) -> int:
    """``released.window``, else the original window of the run's model (MEVA 90, VIBE 16)."""
    from meva.released.weights import ORIGINAL_WINDOWS

    window = OmegaConf.select(cfg, "released.window", default=None)
    if window is not None:
        if isinstance(window, bool) or not isinstance(window, int) or window < 1:
            raise ValueError(
                f"released.window: expected a positive number of frames, got {window!r}"
            )
        return window
    return ORIGINAL_WINDOWS[str(cfg.model.name).upper()]


def released_config(cfg: DictConfig) -> DictConfig:
    """``cfg`` itself without ``released.checkpoint``; else a copy whose ``model.seqlen`` is the
    released window (so ``eval.window``, which follows it by default, is too), after checking
    that ``stage`` is one a released model serves."""
    path = released_checkpoint(cfg)
    if path is None:
        if OmegaConf.select(cfg, "released.vae", default=None) is not None:
            raise ValueError(
                "released.vae: a VAE file is used beside a MEVA checkpoint; give "
                "released.checkpoint=PATH too"
            )
        return cfg
    if cfg.stage not in RELEASED_STAGES:
        raise ValueError(
            f"released.checkpoint={path}: a released model is evaluated or run, "
            f"never trained; use stage=eval or stage=predict (got stage={cfg.stage})"
        )
    out = cfg.copy()
    OmegaConf.update(out, "model.seqlen", released_window(cfg), merge=False)
    return out


def run_released_stage(cfg: DictConfig, out_dir: str | Path) -> dict[str, Any]:
    """Import ``released.checkpoint`` (and ``released.vae``) into ``out_dir/model.pt``; returns
    the summary that becomes the artifact's ``metrics.json`` (kind, file name, SHA-256, sizes,
    the body-model keys ignored and the keys the original's forward never reads)."""
    from meva.geometry.body import build_body_model
    from meva.released.files import read_released
    from meva.released.weights import build_released
    from meva.training.video_model import MODEL_FILE, save_video_model

    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    released = read_released(released_checkpoint(cfg))
    wanted = str(cfg.model.name)
    if released.kind in ("VAErecV2", "VAErec"):
        raise ValueError(
            f"released.checkpoint={released.path} is a {released.kind} (a motion VAE), "
            "not a video model; give a MEVA or VIBE checkpoint, and a MEVA's VAE "
            "file as released.vae"
        )
    if released.kind.lower() != wanted:
        raise ValueError(
            f"released.checkpoint={released.path} is a {released.kind} checkpoint, "
            f"but the run's model is {wanted}; add model={released.kind.lower()}"
        )
    vae_path = OmegaConf.select(cfg, "released.vae", default=None)
    vae = read_released(vae_path) if vae_path is not None else None
    body_cfg = plain(cfg.body)
    built = build_released(
        released, build_body_model(**body_cfg), plain(cfg.model), released_window(cfg), vae
    )
    origin = {"kind": released.kind, "file": released.path.name, "sha256": released.sha256}
    save_video_model(
        out_dir / MODEL_FILE,
        built.model,
        built.model_cfg,
        built.vae_cfg,
        body_cfg,
        built.feature_dim,
        selected=f"released {released.kind} {released.path.name}",
        val_metrics={},
        released=origin,
    )
    log.info(
        "Imported the released %s %s (sha256 %s…): window %d, %d-d features; %d body-model "
        "keys ignored, unused by the original's forward: %s",
        released.kind,
        released.path.name,
        released.sha256[:12],
        built.model.seqlen,
        built.feature_dim,
        len(released.ignored),
        ", ".join(built.unused) or "none",
    )
    return {
        **origin,
        "window": built.model.seqlen,
        "feature_dim": built.feature_dim,
        "vae_file": None if vae is None else vae.path.name,
        "model": built.model_cfg,
        "vae": built.vae_cfg,
        "ignored_body_keys": list(released.ignored),
        "unused_keys": list(built.unused),
    }
