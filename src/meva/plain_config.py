"""Config nodes as plain Python: an OmegaConf node becomes resolved dicts, lists and scalars.

Configured code takes plain mappings, so it runs the same from a composed Hydra config, a
test's dict or a stored ``config.yaml``; :func:`plain` is the one conversion. The run store's
stricter :func:`meva.store.keys.to_plain`, which also refuses missing values and values with no
stable text form, is what stage keys are hashed from.
"""

from __future__ import annotations

from typing import Any

from omegaconf import OmegaConf

__all__ = ["plain"]


def plain(node: Any) -> Any:
    """``node`` resolved into plain containers if it is an OmegaConf node, else ``node`` itself."""
    return OmegaConf.to_container(node, resolve=True) if OmegaConf.is_config(node) else node
