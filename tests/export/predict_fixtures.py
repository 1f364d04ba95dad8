"""A finished ``video`` artifact without training (CI sizes, seeded random weights), for the
predict tests: stage=predict only needs a model.pt under the key the pipeline plans."""

from __future__ import annotations

from pathlib import Path

import torch
from omegaconf import DictConfig

from ci_config import ci_cfg
from meva import pipeline
from meva.geometry.body import build_body_model
from meva.models.vae import MotionVAE
from meva.models.vibe import VIBE
from meva.plain_config import plain
from meva.store import RunStore, run_stage
from meva.training.video_model import MODEL_FILE, build_video_model, save_video_model
from meva.video.keypoint_features import KEYPOINT_FEATURE_DIM


def predict_cfg(root: Path, *overrides: str) -> DictConfig:
    """The CI experiment with its run store under ``root``, ``stage=predict``."""
    return ci_cfg(root, "predict", *overrides)


def make_video_artifact(cfg: DictConfig, seed: int = 0) -> tuple[str, Path]:
    """Write a random-weight model.pt as the finished video artifact ``cfg`` plans; returns its
    key and the model file."""
    plan = next(p for p in pipeline.plan_stages(cfg) if p.stage == "video")
    torch.manual_seed(seed)
    body = build_body_model(**plain(cfg.body))
    vae_cfg = dict(plain(cfg.vae.model)) if cfg.model.name == "meva" else None
    vae = MotionVAE(**vae_cfg) if vae_cfg is not None else None
    keypoints = cfg.video.get("features", "backbone") == "keypoints"
    dim = KEYPOINT_FEATURE_DIM if keypoints else int(cfg.video.feature_dim)
    model = build_video_model(plain(cfg.model), dim, body, vae)
    mean = (torch.zeros(10), torch.tensor([0.9, 0.0, 0.1]))
    if isinstance(model, VIBE):  # VIBE starts its regressor from a mean pose: the rest pose
        mean = (*mean, torch.eye(3)[:, :2].T.reshape(-1).repeat(24))
    model.set_mean_parameters(*mean)

    def save(artifact, resume: bool) -> dict:
        save_video_model(
            artifact.path / MODEL_FILE,
            model,
            plain(cfg.model),
            vae_cfg,
            plain(cfg.body),
            dim,
            "random",
            {"pa_mpjpe": 0.0},
        )
        return {"checkpoint": MODEL_FILE}

    result = run_stage(
        RunStore(Path(cfg.paths.runs_dir)),
        "video",
        plan.key,
        plan.config,
        save,
        upstream=plan.upstream,
    )
    return plan.key, result.artifact.path / MODEL_FILE
