"""The documents a new user reads: they exist, cite the report properly and name real tests."""

from __future__ import annotations

import ast
import re
import subprocess
import sys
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


USER_FACING = ["docs/errata.md", "docs/interface.md", "docs/index.md", "README.md",
               *sorted(f"examples/{p.name}" for p in (ROOT / "examples").glob("*.py"))]


@pytest.mark.parametrize("path", USER_FACING)
def test_no_in_house_wording_or_open_todo(path):
    text = (ROOT / path).read_text(encoding="utf-8")
    for phrase in ("TODO", "owner to confirm", "owned by", "control engineers", "candidate",
                   "the lead"):
        assert phrase not in text, f"{path} still says {phrase!r}"
    assert not re.search(r"\(issue \d+\)", text), f"{path} cites an in-house issue number"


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


def _readme() -> str:
    return (ROOT / "README.md").read_text(encoding="utf-8")


def test_readme_example_prints_rounded_values():
    block = re.findall(r"```python\n(.*?)```", _readme(), flags=re.S)[0]
    completed = subprocess.run(
        [sys.executable, "-c", block], capture_output=True, text=True, timeout=120
    )
    assert completed.returncode == 0, completed.stderr
    lines = completed.stdout.strip().splitlines()
    assert len(lines) == 4
    for line in lines:
        assert not re.search(r"\de[-+]?\d", line), line  # no 4.36e-15 round-off
        assert "-0." not in line
        for token in re.findall(r"\d+\.\d+", line):
            assert len(token.split(".")[1]) <= 6


def test_readme_lists_every_example():
    text = _readme()
    for script in sorted((ROOT / "examples").glob("*.py")):
        assert f"`{script.name}`" in text, script.name


def test_examples_write_into_their_own_folder():
    """Every example that saves results writes to argv[1] or ./examples-out, never to the
    report's ppp-pin-out (running it would overwrite the report's files)."""
    savers = 0
    for script in sorted((ROOT / "examples").glob("*.py")):
        source = script.read_text(encoding="utf-8")
        assert "ppp-pin-out" not in source, script.name
        if ".save(" in source:
            savers += 1
            assert 'out = sys.argv[1] if len(sys.argv) > 1 else "examples-out"' in source
            assert ".save(out" in source, script.name
    assert savers >= 12


def test_readme_states_the_python_requirement_and_the_install_cost():
    text = _readme()
    pyproject = (ROOT / "pyproject.toml").read_text(encoding="utf-8")
    version = re.search(r'^requires-python = ">=([\d.]+)"', pyproject, re.M).group(1)
    assert f"Python {version} or newer" in text
    assert re.search(r"`pip install \.` .* \d+(\.\d+)? [MG]B", text)
    assert re.search(r'`pip install "\.\[test\]"` .* \d+(\.\d+)? [MG]B', text)
