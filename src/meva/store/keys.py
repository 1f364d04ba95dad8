"""Stage keys: a stable hash of exactly the config a stage depends on plus its upstream keys.

A key is ``<stage>-<16 hex digits>``: the first 64 bits of the SHA-256 of a canonical JSON
document ``{"schema", "stage", "config", "upstream"}``. Canonical means:

- keys sorted, no whitespace, so dict order never matters;
- interpolations resolved (an OmegaConf config is resolved first; a leftover ``${...}`` string in a
  plain dict is an error, since its value would depend on a config the key cannot see);
- numbers normalised: an integral finite float hashes as the int (``1`` and ``1.0`` agree), other
  floats by their shortest round-trip repr; booleans stay distinct from ints (``True`` ≠ ``1``);
- tuples hash as lists, ``pathlib`` paths as their POSIX string, enums by name.

Only what the caller passes is hashed: the run directory, the machine and any path are not part
of a key unless the caller includes them in ``config`` (so keep data *paths* out of key subsets and
put data *fingerprints* there instead, or in provenance). :func:`select` picks the subset out of a
composed config by dotted paths. ``KEY_SCHEMA`` is hashed too: bump it when this canonical form
changes, so old artifacts are never mistaken for new ones.
"""

from __future__ import annotations

import enum
import hashlib
import json
import math
import re
from collections.abc import Mapping, Sequence
from pathlib import PurePath
from typing import Any

from omegaconf import DictConfig, ListConfig, OmegaConf
from omegaconf.errors import OmegaConfBaseException

KEY_SCHEMA = 1
KEY_HEX_DIGITS = 16

STAGE_NAME_PATTERN = re.compile(r"[a-z][a-z0-9_]*")
_KEY_PATTERN = re.compile(r"[A-Za-z0-9][A-Za-z0-9_.=-]*")
_INTERPOLATION = re.compile(r"\$\{")
_MISSING = object()


def check_stage_name(stage: str) -> str:
    """Return ``stage`` if it is a valid stage name (lower-case identifier), else raise."""
    if not isinstance(stage, str) or not STAGE_NAME_PATTERN.fullmatch(stage):
        raise ValueError(
            f"stage: expected a lower-case identifier such as 'vae' or 'video', got {stage!r}"
        )
    return stage


def check_key(key: str) -> str:
    """Return ``key`` if it is safe as a folder name (letters, digits, ``_.=-``), else raise."""
    if not isinstance(key, str) or not _KEY_PATTERN.fullmatch(key) or ".." in key:
        raise ValueError(
            f"key: expected a stage key such as 'vae-0123456789abcdef' "
            f"(letters, digits, '_', '.', '=', '-'), got {key!r}"
        )
    return key


def to_plain(config: Any, where: str = "config") -> Any:
    """Resolve an OmegaConf node (or walk a plain structure) into plain dicts, lists and scalars.

    Raises ``ValueError`` for an unresolvable or missing value and for a leftover ``${...}``
    interpolation string, ``TypeError`` for a value with no stable text form; both name the path.
    """
    if isinstance(config, DictConfig | ListConfig):
        try:
            config = OmegaConf.to_container(config, resolve=True, throw_on_missing=True)
        except OmegaConfBaseException as error:
            raise ValueError(f"{where}: cannot resolve the config: {error}") from error
    return _plain(config, where)


def _plain(value: Any, where: str) -> Any:
    if isinstance(value, DictConfig | ListConfig):
        return to_plain(value, where)
    if isinstance(value, Mapping):
        out = {}
        for name, item in value.items():
            if not isinstance(name, str):
                raise TypeError(f"{where}: dict keys must be strings, got {name!r}")
            out[name] = _plain(item, f"{where}.{name}")
        return out
    if isinstance(value, list | tuple):
        return [_plain(item, f"{where}[{i}]") for i, item in enumerate(value)]
    if isinstance(value, str):
        if _INTERPOLATION.search(value):
            raise ValueError(
                f"{where}: unresolved interpolation {value!r}; pass a resolved config "
                "(an OmegaConf DictConfig is resolved automatically)"
            )
        return value
    if value is None or isinstance(value, bool | int | float):
        return value
    if isinstance(value, PurePath):
        return value.as_posix()
    if isinstance(value, enum.Enum):
        return value.name
    if hasattr(value, "item") and getattr(value, "shape", None) == ():  # numpy / torch scalar
        return _plain(value.item(), where)
    raise TypeError(
        f"{where}: {type(value).__name__} has no stable text form for a stage key; "
        "use str, int, float, bool, None, lists or dicts"
    )


def _normalise_numbers(value: Any) -> Any:
    if isinstance(value, dict):
        return {name: _normalise_numbers(item) for name, item in value.items()}
    if isinstance(value, list):
        return [_normalise_numbers(item) for item in value]
    if isinstance(value, float) and math.isfinite(value) and value.is_integer():
        return int(value)
    return value


def canonical_json(config: Any) -> str:
    """The canonical JSON text of ``config`` (resolved, sorted, numbers normalised)."""
    plain = _normalise_numbers(to_plain(config))
    return json.dumps(plain, sort_keys=True, separators=(",", ":"), ensure_ascii=False)


def stage_key(stage: str, config: Mapping[str, Any], upstream: Mapping[str, str]) -> str:
    """Return ``'<stage>-<hex>'``, the key of ``stage`` run on ``config`` after ``upstream``.

    Args:
        stage: the stage name (``'vae'``, ``'video'``, ``'eval'``).
        config: exactly the config subset the stage depends on (a DictConfig is resolved).
        upstream: upstream stage name → its key (``{'vae': 'vae-…'}``); ``{}`` for a first stage.
    """
    check_stage_name(stage)
    if not isinstance(config, Mapping | DictConfig):
        raise TypeError(f"config: expected a mapping or DictConfig, got {type(config).__name__}")
    if not isinstance(upstream, Mapping):
        raise TypeError(f"upstream: expected a mapping stage → key, got {type(upstream).__name__}")
    for name, key in upstream.items():
        check_stage_name(name)
        check_key(key)
    payload = {
        "schema": KEY_SCHEMA,
        "stage": stage,
        "config": to_plain(config, f"{stage} config"),
        "upstream": dict(upstream),
    }
    digest = hashlib.sha256(canonical_json(payload).encode("utf-8")).hexdigest()
    return f"{stage}-{digest[:KEY_HEX_DIGITS]}"


def select(
    cfg: DictConfig | Mapping[str, Any], include: Sequence[str], exclude: Sequence[str] = ()
) -> dict[str, Any]:
    """Pick dotted paths out of a config, resolved, as a nested plain dict.

    ``select(cfg, ["motion", "vae", "seed"], exclude=["vae.log_every"])`` returns
    ``{"motion": {...}, "vae": {... without log_every}, "seed": 0}``. Only the selected subtrees are
    resolved, so an interpolation elsewhere (``${hydra:...}``) does not need to resolve. A path
    that does not exist raises ``ValueError`` naming it (in ``include`` and in ``exclude``).
    """
    if isinstance(include, str) or isinstance(exclude, str):
        raise TypeError("include/exclude: expected lists of dotted paths, not a single string")
    root = cfg if isinstance(cfg, DictConfig) else OmegaConf.create(to_plain(cfg, "cfg"))
    selected: dict[str, Any] = {}
    for path in include:
        _insert(selected, _path_parts(path, "include"), to_plain(_lookup(root, path), path))
    for path in exclude:
        _lookup(root, path)  # a typo in an exclude list must not pass silently
        _remove(selected, _path_parts(path, "exclude"))
    return selected


def _path_parts(path: str, argument: str) -> list[str]:
    parts = path.split(".") if isinstance(path, str) else []
    if not parts or any(not part for part in parts):
        raise ValueError(f"{argument}: expected a dotted path such as 'vae.lr', got {path!r}")
    return parts


def _lookup(root: DictConfig, path: str) -> Any:
    try:
        value = OmegaConf.select(root, path, default=_MISSING, throw_on_missing=True)
    except OmegaConfBaseException as error:
        raise ValueError(f"config path {path!r} cannot be resolved: {error}") from error
    if value is _MISSING:
        raise ValueError(f"config path {path!r} does not exist in the composed config")
    return value


def _insert(tree: dict[str, Any], parts: list[str], value: Any) -> None:
    for part in parts[:-1]:
        tree = tree.setdefault(part, {})
    tree[parts[-1]] = value


def _remove(tree: dict[str, Any], parts: list[str]) -> None:
    for part in parts[:-1]:
        tree = tree.get(part)
        if not isinstance(tree, dict):
            return  # the excluded path is outside every included subtree
    tree.pop(parts[-1], None)
