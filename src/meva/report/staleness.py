"""Which source a stage's result depends on, and whether it changed since a run.

A stage's **source fingerprint** is the SHA-256 of every file in the transitive closure of
``meva.*`` imports of the module that computes it (:data:`STAGE_ENTRIES`, the modules
:func:`meva.pipeline._stage_compute` calls), found by static analysis of the files under
``src/meva`` (imports inside functions count too: they run when the stage does), plus the
packages' ``__init__`` files Python executes on the way and the non-Python files beside the
modules (``skeleton_conventions.json``). Files are named by their POSIX path relative to ``src/``
(``meva/training/vae_stage.py``), so a fingerprint holds no machine path.

A record keeps, of that closure, the Python files of the modules its process had imported when the
stage finished (:func:`imported_only`; the data files stay): a module that never ran cannot have
changed the result, so code reached only under another configuration (a lazy import inside a
function, e.g. another data source's) is not part of the runs that did not use it, and editing
it does not make them stale.

A run is **stale** when a file of its fingerprint has changed or gone since
(:func:`changed_files`). ``meva.pipeline`` itself is not part of any closure: it plans keys and
dispatches, and the config it hands over is in the key already.
"""

from __future__ import annotations

import ast
import hashlib
from collections.abc import Collection, Mapping
from pathlib import Path

__all__ = ["CONFIG_SELECTED", "SRC", "STAGE_ENTRIES", "SourceTree", "changed_files",
           "imported_only", "module_of", "source_closure", "source_fingerprint"]  # fmt: skip

# src/meva/report/staleness.py → src/
SRC = Path(__file__).resolve().parents[2]
# The module that computes each stage (meva.pipeline._stage_compute imports exactly these).
STAGE_ENTRIES: dict[str, str] = {
    "vae": "meva.training.vae_stage",
    "video": "meva.training.video_stage",
    "eval": "meva.training.eval_stage",
    "released": "meva.released.stage",
}
# The only modules of a closure imported lazily (inside a function): each is reached only when a
# config selects it, and imports everything it uses at its top level, so a run that used it has
# it in sys.modules and a run that did not cannot depend on it (tests/report/test_staleness.py
# holds every closure to this). Module → the config that selects it.
CONFIG_SELECTED: dict[str, str] = {"meva.video.real_keypoints": "video=real_keypoints"}
_DATA_SUFFIXES = (".json", ".yaml", ".yml", ".txt", ".csv", ".npz", ".npy")


class SourceTree:
    """The ``meva`` sources under one ``src/`` folder, with their hashes read once."""

    def __init__(self, src: Path | None = None) -> None:
        self.src = Path(src or SRC).resolve()
        self._hashes: dict[str, str | None] = {}

    def module_file(self, module: str) -> Path | None:
        """The file of a dotted ``meva`` module (a package is its ``__init__.py``), or None."""
        base = self.src.joinpath(*module.split("."))
        for path in (base.with_suffix(".py"), base / "__init__.py"):
            if path.is_file():
                return path
        return None

    def digest(self, relative: str) -> str | None:
        """``sha256:<hex>`` of ``src/<relative>``, or None when the file is gone."""
        if relative not in self._hashes:
            path = self.src / relative
            self._hashes[relative] = (f"sha256:{hashlib.sha256(path.read_bytes()).hexdigest()}"
                                      if path.is_file() else None)  # fmt: skip
        return self._hashes[relative]


_DEFERRED = (ast.FunctionDef, ast.AsyncFunctionDef, ast.Lambda)  # bodies that run when called


def _nodes(root: ast.AST, eager_only: bool) -> list[ast.AST]:
    """Every node under ``root``; with ``eager_only`` none inside a function or lambda (what
    runs when the module is imported)."""
    if not eager_only:
        return list(ast.walk(root))
    out, todo = [], [root]
    while todo:
        node = todo.pop()
        out.append(node)
        todo += [c for c in ast.iter_child_nodes(node) if not isinstance(c, _DEFERRED)]
    return out


def _imports(tree: SourceTree, module: str, path: Path, eager_only: bool = False) -> set[str]:
    """The ``meva`` modules ``module`` imports anywhere in its body (``eager_only``: outside
    functions; ``from meva.a import b`` counts as ``meva.a.b`` when that is a module, else as
    ``meva.a``)."""
    is_package = path.name == "__init__.py"
    found: set[str] = set()
    parsed = ast.parse(path.read_text(encoding="utf-8"), str(path))
    for node in _nodes(parsed, eager_only):
        if isinstance(node, ast.Import):
            found.update(a.name for a in node.names if a.name.split(".")[0] == "meva")
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = module.split(".") if is_package else module.split(".")[:-1]
                base = base[: len(base) - node.level + 1]
                target = ".".join([*base, node.module] if node.module else base)
            else:
                target = node.module or ""
            if target.split(".")[0] != "meva":
                continue
            for alias in node.names:
                sub = f"{target}.{alias.name}"
                found.add(sub if tree.module_file(sub) is not None else target)
    return {m for m in found if tree.module_file(m) is not None}


def _with_parents(module: str) -> list[str]:
    """``meva.a.b`` → ``meva``, ``meva.a``, ``meva.a.b`` (importing it runs each ``__init__``)."""
    parts = module.split(".")
    return [".".join(parts[: i + 1]) for i in range(len(parts))]


def source_closure(entry: str, src: Path | None = None, eager_only: bool = False) -> list[str]:
    """The files (POSIX, relative to ``src/``) of ``entry``'s transitive ``meva`` imports, its
    packages' ``__init__`` files and the data files beside them, sorted. ``eager_only``: only the
    imports that run when a module is imported (not those inside functions)."""
    tree = SourceTree(src)
    if tree.module_file(entry) is None:
        raise ValueError(f"{entry}: no such module under {tree.src}")
    seen: set[str] = set()
    todo = _with_parents(entry)
    while todo:
        module = todo.pop()
        if module in seen:
            continue
        seen.add(module)
        path = tree.module_file(module)
        if path is None:
            continue
        for imported in _imports(tree, module, path, eager_only):
            todo += [m for m in _with_parents(imported) if m not in seen]
    files = {tree.module_file(m) for m in seen} - {None}
    folders = {f.parent for f in files}
    files |= {p for d in folders for p in d.iterdir()
              if p.is_file() and p.suffix in _DATA_SUFFIXES}  # fmt: skip
    return sorted(f.relative_to(tree.src).as_posix() for f in files)


def source_fingerprint(stage: str, src: Path | None = None) -> dict[str, str]:
    """``{path relative to src/: 'sha256:<hex>'}`` of the source ``stage``'s result depends on."""
    if stage not in STAGE_ENTRIES:
        raise ValueError(f"stage: expected one of {sorted(STAGE_ENTRIES)}, got {stage!r}")
    tree = SourceTree(src)
    return {path: str(tree.digest(path)) for path in source_closure(STAGE_ENTRIES[stage], tree.src)}


def module_of(relative: str) -> str | None:
    """The dotted module of a Python file named relative to ``src/`` (``meva/a/__init__.py`` →
    ``meva.a``), None for a data file."""
    if not relative.endswith(".py"):
        return None
    parts = relative[: -len(".py")].split("/")
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def imported_only(fingerprint: Mapping[str, str], modules: Collection[str]) -> dict[str, str]:
    """``fingerprint`` restricted to the Python files of ``modules`` (e.g. ``sys.modules`` when
    the stage finished) and every data file."""
    return {path: digest for path, digest in fingerprint.items()
            if module_of(path) is None or module_of(path) in modules}  # fmt: skip


def changed_files(fingerprint: Mapping[str, str], tree: SourceTree) -> tuple[str, ...]:
    """The files of ``fingerprint`` that differ in ``tree`` now (``' (deleted)'`` when gone)."""
    changed = []
    for path, digest in sorted(fingerprint.items()):
        now = tree.digest(path)
        if now != digest:
            changed.append(path if now is not None else f"{path} (deleted)")
    return tuple(changed)
