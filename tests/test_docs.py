"""The documents a new user reads: they exist, cite the report properly and name real tests."""

from __future__ import annotations

import ast
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
ERRATA = ROOT / "docs" / "errata.md"


def _test_names(path: Path) -> set[str]:
    tree = ast.parse(path.read_text(encoding="utf-8"))
    return {node.name for node in ast.walk(tree) if isinstance(node, ast.FunctionDef)}


def cited_tests(text: str) -> list[tuple[str, str]]:
    """(file, function) of every ``tests/x.py::name`` and following ``::name`` in ``text``."""
    cited = []
    current = None
    for match in re.finditer(r"`(tests/[\w/]+\.py)?::(\w+)`", text):
        current = match.group(1) or current
        if current is None:
            raise AssertionError(f"::{match.group(2)} cited before any test file")
        cited.append((current, match.group(2)))
    return cited


def test_readme_points_to_the_interface_shipped_in_the_repository():
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    assert "(docs/interface.md)" in readme
    assert "INTERFACE.md" not in readme
    interface = (ROOT / "docs" / "interface.md").read_text(encoding="utf-8")
    for promise in ("load_robot", "ppp-pin run", "NAME.npz", "NAME.json", "ppp-pin show"):
        assert promise in interface


def test_errata_cite_the_report_by_title_and_course_not_by_a_path():
    text = ERRATA.read_text(encoding="utf-8")
    assert "*Advanced Control Systems Report*" in text
    assert "Università degli Studi di Verona" in text
    assert "Computer Engineering for Robotics and Smart Industry" in text
    assert not re.search(r"[\w.]*/seed/|\.txt`|\.\./", text)


@pytest.mark.parametrize("path", ["docs/errata.md", "docs/interface.md", "README.md"])
def test_no_in_house_wording_or_open_todo(path):
    text = (ROOT / path).read_text(encoding="utf-8")
    for phrase in ("TODO", "owner to confirm", "owned by", "control engineers", "candidate"):
        assert phrase not in text, f"{path} still says {phrase!r}"


def test_every_erratum_names_a_test_and_every_named_test_exists():
    text = ERRATA.read_text(encoding="utf-8")
    for number in range(1, 21):
        start = text.index(f"### E{number}.")
        end = text.find("\n### ", start + 1)
        assert "tests/" in text[start:end], f"E{number} names no test"
    cited = cited_tests(text)
    assert len(cited) > 30
    for file, name in cited:
        assert name in _test_names(ROOT / file), f"{file}::{name} does not exist"
