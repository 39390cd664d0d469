"""The closed-loop analysis examples run headless; their printed verdicts are the theory's.

The scripts run as subprocesses (Agg backend), all started at once; each writes its figure
into a folder of its own.
"""

from __future__ import annotations

import re

import numpy as np
import pytest
from _examples import run_into_folders

SCRIPTS = tuple(
    f"examples/analysis_{family}.py"
    for family in ("joint", "adaptive", "operational", "interaction", "force")
)


@pytest.fixture(scope="module")
def outputs(tmp_path_factory):
    return run_into_folders(tmp_path_factory, SCRIPTS)


@pytest.mark.parametrize("script", SCRIPTS)
def test_example_runs(outputs, script):
    done, folder = outputs[script]
    assert done.returncode == 0, done.stderr
    assert "relative difference" in done.stdout  # the Jacobian check is printed
    figures = list(folder.glob("*.png"))
    assert len(figures) == (0 if "adaptive" in script else 1)


@pytest.mark.parametrize("script", [s for s in SCRIPTS if "adaptive" not in s])
def test_unsaturated_runs_agree_with_the_prediction(outputs, script):
    out = outputs[script][0].stdout
    verdicts = [line for line in out.splitlines() if "verdict:" in line]
    unsaturated = [
        line
        for line in verdicts
        if ("without saturation" in line or "started in contact" in line)
        and "time-varying" not in line
    ]
    assert unsaturated and all("verdict: agrees" in line for line in unsaturated)
    # the report's own runs (saturated, out of contact at the start) are flagged
    assert "valid: False" in out


def test_force_example_prints_the_contact_cubic(outputs):
    out = outputs["examples/analysis_force.py"][0].stdout
    line = next(row for row in out.splitlines() if row.startswith("roots of the contact cubic"))
    numbers = [float(x) for x in re.findall(r"-?\d+\.\d+", line)]
    assert min(numbers[::2]) == pytest.approx(-43.275, abs=1e-3)


def test_adaptive_example_modes(outputs):
    out = outputs["examples/analysis_adaptive.py"][0].stdout
    expected = [float(x) for x in re.findall(r"-?\d+\.\d+", out.splitlines()[-1])]
    omegas = [float(x) for x in re.findall(r"omega_n = (\d+\.?\d*)", out)]
    np.testing.assert_allclose(sorted(omegas), sorted(-np.array(expected)), rtol=1e-3)
    assert "valid: False" in out and "theta_hat is frozen" in out
