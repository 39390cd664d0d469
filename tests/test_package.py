"""Packaging and the README: the promises a newcomer relies on first."""

from __future__ import annotations

import importlib.metadata
import json
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import ppp_pin

ROOT = Path(__file__).resolve().parent.parent
README = ROOT / "README.md"


def _readme_python_blocks() -> list[str]:
    return re.findall(r"```python\n(.*?)```", README.read_text(), flags=re.S)


def test_readme_opens_with_the_two_commands():
    text = README.read_text()
    bash_blocks = re.findall(r"```bash\n(.*?)```", text, flags=re.S)
    assert "ppp-pin report" in bash_blocks[0]
    assert "pip install ." in bash_blocks[0]
    assert "pytest" in bash_blocks[1] and '".[test]"' in bash_blocks[1]
    ci = (ROOT / ".ci" / "run").read_text()
    assert '.venv/bin/pip install -q ".[test]"' in ci and ".venv/bin/pytest" in ci


def test_readme_example_runs_and_prints_the_report_numbers():
    blocks = _readme_python_blocks()
    assert blocks, "the README has no python example"
    completed = subprocess.run(
        [sys.executable, "-c", blocks[0]], capture_output=True, text=True, timeout=120
    )
    assert completed.returncode == 0, completed.stderr
    numbers = [
        np.array([float(value) for value in line.strip().strip("[]").split()])
        for line in completed.stdout.strip().splitlines()
    ]
    np.testing.assert_allclose(numbers[0], [0.2, 0.2, 0.2502], atol=1e-12)
    np.testing.assert_allclose(numbers[1], [2.88 + 2.88 + 2.0, 2.88 + 2.0, 2.0], atol=1e-9)
    np.testing.assert_allclose(numbers[2], [0.0, (2.88 + 2.0) * 9.81, 0.0], atol=1e-9)
    np.testing.assert_allclose(numbers[3], [0.3 - 0.2, 0.3 - 0.2502, 0.3 - 0.2], atol=1e-12)


def test_packaged_urdf_is_found_from_anywhere(tmp_path):
    code = "import ppp_pin; r = ppp_pin.load_robot(); print(r.name, r.nq, r.ee_frame)"
    completed = subprocess.run(
        [sys.executable, "-c", code], cwd=tmp_path, capture_output=True, text=True, timeout=60
    )
    assert completed.returncode == 0, completed.stderr
    assert completed.stdout.split() == ["ppp", "3", "ee"]


def test_wheel_ships_the_urdf():
    distribution = importlib.metadata.distribution("ppp-pin")
    direct_url = distribution.read_text("direct_url.json")
    if direct_url and json.loads(direct_url).get("dir_info", {}).get("editable"):
        pytest.skip("editable install: the URDF is read from the repository's urdf/")
    files = {str(path) for path in distribution.files or []}
    assert "ppp_pin/urdf/ppp.urdf" in files


def test_top_level_urdf_is_the_packaged_one():
    packaged = ppp_pin.robot.urdf_path("ppp")
    assert packaged.read_bytes() == (ROOT / "urdf" / "ppp.urdf").read_bytes()


def test_import_is_light():
    code = (
        "import sys, ppp_pin; heavy = [m for m in ('matplotlib', 'meshcat', 'sympy', 'yourdfpy')"
        " if m in sys.modules]; print(heavy)"
    )
    completed = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert completed.returncode == 0, completed.stderr
    assert completed.stdout.strip() == "[]"


@pytest.mark.parametrize("command", [["ppp-pin"], [sys.executable, "-m", "ppp_pin"]])
def test_command_lists_every_experiment(command):
    if command == ["ppp-pin"]:
        executable = Path(sys.executable).with_name("ppp-pin")
        if not executable.exists():
            pytest.skip("the ppp-pin script is not installed next to this interpreter")
        command = [str(executable)]
    completed = subprocess.run([*command, "list"], capture_output=True, text=True, timeout=60)
    assert completed.returncode == 0, completed.stderr
    listed = [line.split()[0] for line in completed.stdout.strip().splitlines()]
    assert listed == list(ppp_pin.experiments.names())


def test_bad_usage_exits_2():
    completed = subprocess.run(
        [sys.executable, "-m", "ppp_pin", "frobnicate"], capture_output=True, text=True
    )
    assert completed.returncode == 2
    assert "invalid choice" in completed.stderr


def test_every_readme_example_runs(tmp_path):
    for block in _readme_python_blocks():
        completed = subprocess.run(
            [sys.executable, "-c", block],
            cwd=tmp_path,
            capture_output=True,
            text=True,
            timeout=300,
        )
        assert completed.returncode == 0, completed.stderr
    assert (tmp_path / "out" / "compliance_contact.npz").is_file()
