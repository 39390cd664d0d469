"""Examples 16 (UR5) and 17 (Panda) run headless and print results that agree with theory.

Both scripts run as subprocesses at once, with the Agg backend and no display, each into its
own folder; every result file they promise must exist, and each printed steady state must
match the theory printed beside it.
"""

from __future__ import annotations

import re
import subprocess
from pathlib import Path

import pytest
from _examples import run_into_folders

SCRIPTS = {
    "examples/16_ur5.py": (
        "ur5_joint_inverse_dynamics",
        "ur5_operational_inverse_dynamics",
        "ur5_impedance_contact",
    ),
    "examples/17_panda.py": ("panda_operational_inverse_dynamics", "panda_force_control"),
}


@pytest.fixture(scope="module")
def outputs(tmp_path_factory) -> dict[str, tuple[subprocess.CompletedProcess, Path]]:
    return run_into_folders(tmp_path_factory, SCRIPTS)


@pytest.mark.parametrize("script", SCRIPTS)
def test_example_runs_and_writes_its_results(outputs, script):
    completed, out = outputs[script]
    assert completed.returncode == 0, completed.stderr
    for name in SCRIPTS[script]:
        for suffix in (".npz", ".json", ".png"):
            assert (out / f"{name}{suffix}").stat().st_size > 0


def _pairs(text: str, pattern: str) -> list[tuple[float, float]]:
    return [(float(a), float(b)) for a, b in re.findall(pattern, text)]


def test_ur5_wall_balance_printed_against_theory(outputs):
    text = outputs["examples/16_ur5.py"][0].stdout
    ((x_e, theory),) = _pairs(text, r"along n = ([-\d.]+) m, theory [^=]+= ([-\d.]+) m")
    assert x_e == pytest.approx(theory, abs=2e-6)
    ((force, expected),) = _pairs(text, r"steady force = ([-\d.]+) N, theory [^=]+= ([-\d.]+) N")
    assert force == pytest.approx(expected, abs=1e-3)


def test_panda_force_and_posture_printed(outputs):
    text = outputs["examples/17_panda.py"][0].stdout
    ((force, f_d),) = _pairs(text, r"steady f_e = ([-\d.]+) N, f_d = ([-\d.]+) N")
    assert force == pytest.approx(f_d, abs=1e-4)
    ((start, final),) = _pairs(text, r"from ([\d.]+) to ([\d.]+) rad")
    assert final < start
