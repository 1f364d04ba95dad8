"""The package's import graph has no cycle, counting imports inside functions too."""

from __future__ import annotations

from pathlib import Path

from import_graph import find_cycles, import_graph


def test_the_meva_package_imports_in_no_circle() -> None:
    graph = import_graph()
    assert "meva.motion.retarget" in graph and "meva.video.sources" in graph
    assert "meva.motion.bvh" in graph["meva.motion.retarget"]  # edges are read at all
    assert find_cycles(graph) == []


def test_find_cycles_reports_each_strongly_connected_group() -> None:
    graph = {"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a", "e"}, "e": {"d"}, "f": set()}
    assert sorted(find_cycles(graph)) == [["a", "b", "c"], ["d", "e"]]
    assert find_cycles({"a": {"b"}, "b": set()}) == []


def test_an_import_inside_a_function_counts(tmp_path: Path) -> None:
    pkg = tmp_path / "meva"
    pkg.mkdir()
    (pkg / "__init__.py").write_text("")
    (pkg / "one.py").write_text("from meva import two\n")
    (pkg / "two.py").write_text("def f():\n    from meva.one import x\n    return x\n")
    graph = import_graph(tmp_path)
    assert graph["meva.one"] == {"meva.two"} and graph["meva.two"] == {"meva.one"}
    assert find_cycles(graph) == [["meva.one", "meva.two"]]
