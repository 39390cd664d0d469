"""The bottom layers import nothing above them (issue 26: no import circle through them).

Every ``import`` of the package's own modules is read from the source (lazy ones inside
functions and ``TYPE_CHECKING`` ones included), so a module that reached up to a higher layer
to run it, however late, would show here.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parent.parent / "ppp_pin"

#: A module (or package) of the bottom layers -> the only ppp_pin modules it may import.
BELOW = {
    "errors": set(),
    "_validate": {"errors"},
    "linalg": {"errors"},
    "rotations": {"errors", "_validate", "linalg"},
    "_files": {"errors"},
    "resources": {"errors"},
    "robot": {"errors", "_validate", "_files", "rotations", "robot"},
    "sim/environment": {"errors", "_validate"},
    "sim/stops": {"errors", "robot", "sim/result", "sim/environment"},
    "sim/envelope": {"errors", "settling", "sim/stops"},
}


def _imports(path: Path) -> set[str]:
    """The ppp_pin modules ``path`` imports, as paths under ppp_pin/ without ``.py``."""
    found = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.ImportFrom) and (node.module or "").startswith("ppp_pin"):
            base = node.module.removeprefix("ppp_pin").lstrip(".").replace(".", "/")
            for alias in node.names:
                name = f"{base}/{alias.name}".lstrip("/")
                module = (PACKAGE / f"{name}.py").exists() or (PACKAGE / name).is_dir()
                found.add(name if module else base)
        elif isinstance(node, ast.Import):
            found |= {a.name.removeprefix("ppp_pin.").replace(".", "/") for a in node.names
                      if a.name.startswith("ppp_pin.")}  # fmt: skip
    return {name for name in found if name}


def _layer(name: str) -> str:
    """The key of :data:`BELOW` a module belongs to (``robot/model`` -> ``robot``)."""
    return name if name in BELOW else name.split("/")[0]


@pytest.mark.parametrize("module", sorted(BELOW))
def test_a_bottom_layer_imports_only_what_is_below_it(module):
    paths = sorted((PACKAGE / module).glob("*.py")) or [PACKAGE / f"{module}.py"]
    for path in paths:
        allowed = BELOW[module]
        above = {n for n in _imports(path) if n not in allowed and _layer(n) not in allowed}
        assert not above, f"{path.relative_to(PACKAGE)} imports {sorted(above)}"


#: What the closed-loop theory (ppp_pin/theory/) must never import: the catalogue and what is
#: built on it, the name-based facade ppp_pin.analysis among them.
ABOVE_THE_THEORY = {"experiments", "analysis", "display", "sweep", "report", "cli"}


def test_the_theory_knows_no_catalogue():
    """theory/ imports nothing of the experiments or above, and the experiments take the theory
    from theory/, not from the facade ppp_pin.analysis (which imports them): no
    experiments <-> analysis circle."""
    for path in sorted((PACKAGE / "theory").glob("*.py")):
        above = {n for n in _imports(path) if _layer(n) in ABOVE_THE_THEORY}
        assert not above, f"{path.relative_to(PACKAGE)} imports {sorted(above)}"
    for path in sorted((PACKAGE / "experiments").glob("*.py")):
        assert "analysis" not in {_layer(n) for n in _imports(path)}, path.name
