"""meva.plain_config.plain: OmegaConf nodes become resolved plain containers; others pass."""

from __future__ import annotations

from omegaconf import OmegaConf

from meva.plain_config import plain


def test_plain_resolves_omegaconf_nodes_and_passes_plain_values_through() -> None:
    node = OmegaConf.create({"a": "${b}", "b": 2, "c": [1, "${b}"]})
    out = plain(node)
    assert out == {"a": 2, "b": 2, "c": [1, 2]} and type(out) is dict and type(out["c"]) is list
    already = {"a": 1}
    assert plain(already) is already
    assert plain(None) is None
