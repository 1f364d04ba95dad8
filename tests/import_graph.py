"""The import graph of the ``meva`` package, read from the source, and its cycles.

``python tests/import_graph.py`` prints every module of ``src/meva`` with the ``meva`` modules it
imports — at module level, inside functions and under ``TYPE_CHECKING`` alike, since an import
hidden in a function is still a dependency — and then every cycle (none is the goal;
``tests/test_import_graph.py`` asserts it). ``from meva.a import b`` counts as an import of
``meva.a.b`` when that is a module, else of ``meva.a``.
"""

from __future__ import annotations

import ast
import sys
from pathlib import Path

SRC = Path(__file__).resolve().parents[1] / "src"


def module_names(src: Path = SRC) -> dict[str, Path]:
    """Dotted name → file of every module under ``src/meva`` (a package is its ``__init__``)."""
    out = {}
    for path in sorted((src / "meva").rglob("*.py")):
        parts = path.relative_to(src).with_suffix("").parts
        if parts[-1] == "__init__":
            parts = parts[:-1]
        out[".".join(parts)] = path
    return out


def _resolve(node: ast.ImportFrom, module: str, is_package: bool) -> str:
    if not node.level:
        return node.module or ""
    base = module.split(".") if is_package else module.split(".")[:-1]
    base = base[: len(base) - node.level + 1]
    return ".".join([*base, node.module] if node.module else base)


def imports_of(module: str, path: Path, known: set[str]) -> set[str]:
    """The ``meva`` modules that ``module`` (source ``path``) imports anywhere in its body."""
    found: set[str] = set()
    is_package = path.name == "__init__.py"
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            found.update(a.name for a in node.names if a.name.split(".")[0] == "meva")
        elif isinstance(node, ast.ImportFrom):
            target = _resolve(node, module, is_package)
            if target.split(".")[0] != "meva":
                continue
            for alias in node.names:
                sub = f"{target}.{alias.name}"
                found.add(sub if sub in known else target)
    return {m for m in found if m in known and m != module}


def import_graph(src: Path = SRC) -> dict[str, set[str]]:
    """Module → the ``meva`` modules it imports."""
    names = module_names(src)
    known = set(names)
    return {m: imports_of(m, p, known) for m, p in names.items()}


def find_cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components with more than one module (Tarjan), each sorted."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    cycles: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in sorted(graph[v]):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                component.append(w)
                if w == v:
                    break
            if len(component) > 1:
                cycles.append(sorted(component))

    sys.setrecursionlimit(max(sys.getrecursionlimit(), 10 * len(graph)))
    for v in sorted(graph):
        if v not in index:
            visit(v)
    return cycles


def main() -> None:
    graph = import_graph()
    lines = [f"{m} -> {', '.join(sorted(graph[m])) or '-'}" for m in sorted(graph)]
    cycles = find_cycles(graph)
    lines.append(f"{len(graph)} modules, {sum(map(len, graph.values()))} imports")
    lines.append(f"cycles: {len(cycles)}")
    lines += ["  " + " <-> ".join(c) for c in cycles]
    sys.stdout.write("\n".join(lines) + "\n")


if __name__ == "__main__":
    main()
