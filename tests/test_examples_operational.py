"""The examples of report sections 9-15 run headless and write every experiment's results.

Each script runs as a subprocess (all started at once) with no display and the Agg backend,
into its own output folder. Its printed steady state must agree with the theory it prints
next to it, and the result files it writes must be complete.
"""

from __future__ import annotations

import json
import re
import subprocess
from pathlib import Path

import numpy as np
import pytest
from _examples import ROOT, run_into_folders

from ppp_pin import experiments

#: script → experiments whose result files it writes
SCRIPTS = {
    "examples/09_operational_pd.py": ("operational_pd_gravity", "operational_pd_no_gravity"),
    "examples/10_operational_inverse_dynamics.py": ("operational_inverse_dynamics",),
    "examples/11_compliance.py": ("compliance_free", "compliance_contact"),
    "examples/12_impedance.py": ("impedance_free", "impedance_contact"),
    "examples/13_admittance.py": ("admittance_free", "admittance_contact"),
    "examples/14_force_control.py": ("force_control",),
    "examples/15_parallel_force_position.py": ("parallel_force_position",),
}


@pytest.fixture(scope="module")
def outputs(tmp_path_factory) -> dict[str, tuple[subprocess.CompletedProcess, Path]]:
    return run_into_folders(tmp_path_factory, SCRIPTS)


def test_every_operational_experiment_has_an_example():
    covered = {name for names in SCRIPTS.values() for name in names}
    sections = {spec.name for spec in experiments.specs() if 9 <= spec.section <= 15}
    assert covered == sections
    assert sorted(SCRIPTS) == sorted(
        str(path.relative_to(ROOT))
        for section in range(9, 16)
        for path in ROOT.glob(f"examples/{section:02d}_*.py")
    )


@pytest.mark.parametrize("script", sorted(SCRIPTS))
def test_example_runs_headless_and_writes_its_results(outputs, script):
    completed, out = outputs[script]
    assert completed.returncode == 0, completed.stderr
    for name in SCRIPTS[script]:
        summary = json.loads((out / f"{name}.json").read_text())
        assert summary["name"] == name
        assert (out / f"{name}.png").stat().st_size > 10_000
        with np.load(out / f"{name}.npz") as arrays:
            assert arrays["x"].shape == (len(arrays["t"]), 3)


def floats(text: str) -> list[float]:
    return [float(v) for v in re.findall(r"-?\d+\.\d*(?:e-?\d+)?", text)]


def test_examples_print_steady_states_that_match_their_theory(outputs):
    pd_lines = outputs["examples/09_operational_pd.py"][0].stdout.splitlines()
    short = next(line for line in pd_lines if "short of x_d" in line)
    measured, predicted = floats(short)[:2]
    assert measured == pytest.approx(predicted, abs=1e-5)
    compliance = outputs["examples/11_compliance.py"][0].stdout
    for line in (line for line in compliance.splitlines() if "theory y_e" in line):
        y_e = floats(line.split("x_e = [")[1].split("]")[0])[1]
        assert y_e == pytest.approx(floats(line.split("theory y_e =")[1])[0], abs=1e-5)
    assert "limit: d3" in compliance
    for script in ("examples/14_force_control.py", "examples/15_parallel_force_position.py"):
        identity = next(
            line
            for line in outputs[script][0].stdout.splitlines()
            if " = " in line and ": [" in line
        )
        left, right = identity.split(": ", 1)[1].split("] = [")
        np.testing.assert_allclose(floats(left + "]"), floats(right), atol=1e-3)
