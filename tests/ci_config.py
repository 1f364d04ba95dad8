"""The composed CI-size config the end-to-end tests run: ``experiment=ci trainer=ci``, one stage
chain, the run store and caches under a test's own root."""

from __future__ import annotations

from pathlib import Path

from hydra import compose, initialize_config_dir
from omegaconf import DictConfig

CONF = Path(__file__).resolve().parents[1] / "conf"


def ci_cfg(root: Path, stage: str, *overrides: str) -> DictConfig:
    """The root config at CI sizes for ``stage``, with ``paths.root_dir=root`` and ``overrides``."""
    with initialize_config_dir(str(CONF), version_base="1.3"):
        return compose(
            "config",
            overrides=[
                "experiment=ci",
                "trainer=ci",
                f"stage={stage}",
                f"paths.root_dir={root}",
                *overrides,
            ],
        )
