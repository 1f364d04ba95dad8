"""Runs the stages an experiment needs (``stage=...``) from one composed config.

Each stage is a function ``cfg -> dict`` registered in ``_STAGES``; heavy imports happen inside
the stage so ``--help`` and config inspection stay fast.
"""

from __future__ import annotations

import logging
from collections.abc import Callable

from omegaconf import DictConfig

log = logging.getLogger(__name__)


def _stage_body(cfg: DictConfig) -> dict:
    """Build the body, pose it with random poses, and log joint statistics."""
    from meva.geometry.demo import body_demo

    return body_demo(cfg)


_STAGES: dict[str, Callable[[DictConfig], dict]] = {
    "body": _stage_body,
    "vae": lambda cfg: __import__(
        "meva.training.vae_stage", fromlist=["run_configured_vae_stage"]
    ).run_configured_vae_stage(cfg),
}


def run(cfg: DictConfig) -> float | None:
    """Run ``cfg.stage`` and return its optimised metric (``None`` when there is none)."""
    stage = cfg.stage
    if stage not in _STAGES:
        raise ValueError(f"stage: expected one of {sorted(_STAGES)}, got {stage!r}")
    log.info("Running stage <stage=%s>", stage)
    result = _STAGES[stage](cfg)
    return result.get("optimized_metric")
