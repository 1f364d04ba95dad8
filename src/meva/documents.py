"""JSON and YAML files read as Python documents, with errors that name the file.

:func:`read_document` is the one reader of the project's structured text files (BVH joint maps,
table specs, artifact configs and metrics): a missing file raises ``FileNotFoundError``, text
that does not parse raises ``error`` (``ValueError`` or the caller's subclass of it) with the
parser's message, and, unless ``mapping=False``, a document that is not a mapping at the top is
refused the same way.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any, Literal

import yaml

__all__ = ["read_document"]

_PARSERS = {
    "json": (json.loads, json.JSONDecodeError, "JSON"),
    "yaml": (yaml.safe_load, yaml.YAMLError, "YAML"),
}


def read_document(
    path: str | Path,
    fmt: Literal["json", "yaml"],
    *,
    missing: str = "no such file",
    label: str | None = None,
    mapping: bool = True,
    error: type[ValueError] = ValueError,
) -> Any:
    """Parse the ``fmt`` file at ``path``; messages start with ``label`` (default: the path).

    ``missing`` says what is absent (e.g. ``"no such spec file"``).
    """
    path = Path(path)
    where = str(path) if label is None else label
    if not path.is_file():
        raise FileNotFoundError(f"{where}: {missing}")
    parse, parse_error, name = _PARSERS[fmt]
    try:
        document = parse(path.read_text(encoding="utf-8"))
    except parse_error as err:
        raise error(f"{where}: not valid {name}: {err}") from err
    if mapping and not isinstance(document, dict):
        raise error(f"{where}: expected a mapping at the top, got {type(document).__name__}")
    return document
