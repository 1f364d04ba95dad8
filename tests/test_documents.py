"""meva.documents.read_document: one reader of JSON/YAML files whose errors name the file."""

from __future__ import annotations

from pathlib import Path

import pytest

from meva.documents import read_document


class _SpecError(ValueError):
    pass


def test_a_mapping_document_reads_in_either_format(tmp_path: Path) -> None:
    (tmp_path / "a.json").write_text('{"x": [1, 2]}')
    (tmp_path / "a.yaml").write_text("x: [1, 2]\n")
    assert read_document(tmp_path / "a.json", "json") == {"x": [1, 2]}
    assert read_document(tmp_path / "a.yaml", "yaml") == {"x": [1, 2]}
    (tmp_path / "list.json").write_text("[1, 2]")
    assert read_document(tmp_path / "list.json", "json", mapping=False) == [1, 2]


def test_bad_documents_are_refused_naming_the_file_and_the_problem(tmp_path: Path) -> None:
    with pytest.raises(FileNotFoundError, match=r"gone\.yaml: no such spec file"):
        read_document(tmp_path / "gone.yaml", "yaml", missing="no such spec file")
    (tmp_path / "bad.json").write_text("{not json")
    with pytest.raises(ValueError, match=r"bad\.json: not valid JSON"):
        read_document(tmp_path / "bad.json", "json")
    (tmp_path / "bad.yaml").write_text("a: [1\n")
    with pytest.raises(_SpecError, match=r"^bad\.yaml: not valid YAML"):
        read_document(tmp_path / "bad.yaml", "yaml", label="bad.yaml", error=_SpecError)
    (tmp_path / "list.yaml").write_text("- 1\n")
    with pytest.raises(ValueError, match="expected a mapping at the top, got list"):
        read_document(tmp_path / "list.yaml", "yaml")
