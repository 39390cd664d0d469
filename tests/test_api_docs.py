"""The API reference site: ``mkdocs build --strict`` from the docstrings, offline.

Strict mode turns every warning into a failure: a broken cross-reference, a page missing
from the navigation, a module mkdocstrings cannot find.
"""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent

mkdocs = pytest.importorskip(
    "mkdocs", reason="mkdocs is not installed (pip install '.[docs]' or '.[test]')"
)
pytest.importorskip("mkdocstrings", reason="mkdocstrings is not installed (pip install '.[docs]')")

pytestmark = pytest.mark.docs


def build(config: Path, site: Path) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "mkdocs", "build", "--strict", "-f", str(config), "-d", str(site)],
        capture_output=True,
        text=True,
        timeout=300,
        cwd=config.parent,
    )


def test_api_reference_builds_strictly(tmp_path):
    completed = build(ROOT / "mkdocs.yml", tmp_path / "site")
    assert completed.returncode == 0, completed.stderr[-3000:]
    page = (tmp_path / "site" / "api" / "kinematics" / "index.html").read_text(encoding="utf-8")
    assert "forward" in page and "analytical_jacobian" in page  # docstrings rendered
    assert (tmp_path / "site" / "errata" / "index.html").is_file()
    assert (tmp_path / "site" / "interface" / "index.html").is_file()


def test_a_broken_reference_fails_the_build(tmp_path):
    """The same configuration, plus a page naming a function that does not exist."""
    copy = tmp_path / "repo"
    shutil.copytree(ROOT / "docs", copy / "docs")
    shutil.copytree(ROOT / "ppp_pin", copy / "ppp_pin")
    shutil.copy(ROOT / "mkdocs.yml", copy / "mkdocs.yml")
    (copy / "docs" / "broken.md").write_text(
        "# Broken\n\nSee [`nowhere`][ppp_pin.kinematics.no_such_function].\n", encoding="utf-8"
    )
    config = copy / "mkdocs.yml"
    text = config.read_text(encoding="utf-8")
    config.write_text(text.replace("  - Home: index.md\n", "  - Home: index.md\n"
                                   "  - Broken: broken.md\n"), encoding="utf-8")
    completed = build(config, tmp_path / "site")
    assert completed.returncode != 0
    assert "no_such_function" in completed.stderr
