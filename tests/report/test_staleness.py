"""Source fingerprints: the closure of a stage's ``meva`` imports, read statically, and the files
that changed since; the stage entry modules are the ones the pipeline really calls."""

from __future__ import annotations

import ast
import shutil
from pathlib import Path

from report_fixtures import ROOT

from meva.report.staleness import (
    CONFIG_SELECTED,
    STAGE_ENTRIES,
    SourceTree,
    _imports,  # the closure's own import reader
    changed_files,
    imported_only,
    module_of,
    source_closure,
    source_fingerprint,
)


def _tree(tmp_path: Path) -> Path:
    src = tmp_path / "src"
    files = {
        "meva/__init__.py": "",
        "meva/a/__init__.py": "",
        "meva/a/entry.py": "from meva.a import helper\n\ndef f():\n    from ..b import late\n",
        "meva/a/helper.py": "from . import table\nimport numpy\n",
        "meva/a/table.py": "X = 1\n",
        "meva/a/data.json": "{}\n",
        "meva/b/__init__.py": "",
        "meva/b/late.py": "import meva.c.deep\n",
        "meva/c/__init__.py": "",
        "meva/c/deep.py": "",
        "meva/unused.py": "",
    }
    for name, text in files.items():
        (src / name).parent.mkdir(parents=True, exist_ok=True)
        (src / name).write_text(text)
    return src


def test_the_closure_follows_every_import_with_its_packages_and_data(tmp_path: Path) -> None:
    src = _tree(tmp_path)
    assert source_closure("meva.a.entry", src) == [
        "meva/__init__.py", "meva/a/__init__.py", "meva/a/data.json", "meva/a/entry.py",
        "meva/a/helper.py", "meva/a/table.py", "meva/b/__init__.py", "meva/b/late.py",
        "meva/c/__init__.py", "meva/c/deep.py",
    ]  # fmt: skip


def test_changed_and_deleted_files_are_named_by_their_path_under_src(tmp_path: Path) -> None:
    src = _tree(tmp_path)
    tree = SourceTree(src)
    fingerprint = {p: str(tree.digest(p)) for p in source_closure("meva.a.entry", src)}
    assert all(v.startswith("sha256:") for v in fingerprint.values())
    assert changed_files(fingerprint, SourceTree(src)) == ()
    (src / "meva/a/table.py").write_text("X = 2\n")
    (src / "meva/c/deep.py").unlink()
    assert changed_files(fingerprint, SourceTree(src)) == ("meva/a/table.py",
                                                           "meva/c/deep.py (deleted)")  # fmt: skip


def test_stage_fingerprints_of_this_checkout(tmp_path: Path) -> None:
    eval_files = source_fingerprint("eval")
    assert {"meva/training/eval_stage.py", "meva/evaluation/metrics.py"} <= set(eval_files)
    assert "meva/pipeline.py" not in eval_files  # plans keys only; the config is in the key
    assert not any(p.startswith("meva/report/") for p in eval_files)
    assert all(not Path(p).is_absolute() for p in eval_files)
    copy = tmp_path / "src"
    shutil.copytree(ROOT / "src" / "meva", copy / "meva",
                    ignore=shutil.ignore_patterns("__pycache__"))  # fmt: skip
    (copy / "meva/training/eval_stage.py").write_text("# changed\n", encoding="utf-8")
    assert changed_files(eval_files, SourceTree(copy)) == ("meva/training/eval_stage.py",)


def test_the_entry_modules_are_those_the_pipeline_calls() -> None:
    """meva.pipeline._stage_compute imports one run_*_stage per stage: from these modules."""
    tree = ast.parse((ROOT / "src" / "meva" / "pipeline.py").read_text())
    compute = next(n for n in ast.walk(tree)
                   if isinstance(n, ast.FunctionDef) and n.name == "_stage_compute")  # fmt: skip
    imported = {n.module for n in ast.walk(compute) if isinstance(n, ast.ImportFrom)
                and any(a.name.startswith("run_") for a in n.names)}  # fmt: skip
    assert imported == set(STAGE_ENTRIES.values())


def test_a_record_keeps_the_modules_its_process_imported_and_every_data_file() -> None:
    fingerprint = {"meva/__init__.py": "sha256:1", "meva/a/__init__.py": "sha256:2",
                   "meva/a/entry.py": "sha256:3", "meva/b/late.py": "sha256:4",
                   "meva/a/data.json": "sha256:5"}  # fmt: skip
    assert module_of("meva/a/__init__.py") == "meva.a" and module_of("meva/a/data.json") is None
    kept = imported_only(fingerprint, {"meva", "meva.a", "meva.a.entry", "numpy"})
    assert kept == {k: v for k, v in fingerprint.items() if k != "meva/b/late.py"}


def test_a_stages_modules_run_when_imported_unless_a_config_selects_them() -> None:
    """The filter of :func:`imported_only` is sound only if no module a run depends on can be
    missing from sys.modules: every closure module is imported eagerly (a cache hit skips the
    function that would import it lazily) or is imported, eagerly, by one of CONFIG_SELECTED."""
    for stage, entry in STAGE_ENTRIES.items():
        # The entry's own imports, wherever they sit, run whenever it computes.
        roots = [entry, *_imports(SourceTree(), entry, SourceTree().module_file(entry))]
        eager = {f for root in roots for f in source_closure(root, eager_only=True)}
        lazy = set(source_closure(entry)) - eager
        named = {f for m in CONFIG_SELECTED for f in source_closure(m, eager_only=True)}
        assert lazy <= named, (stage, sorted(lazy - named))
    for module in CONFIG_SELECTED:
        assert source_closure(module, eager_only=True) == source_closure(module), module
