"""The examples of report sections 6-8 run headless and print what the theory predicts.

The scripts run as subprocesses (matplotlib's Agg backend, cwd a temporary folder), all
started at once to keep this fast.
"""

from __future__ import annotations

import os
import re

import numpy as np
import pytest
from _examples import ROOT, run_at_once

SCRIPTS = ("06_joint_pd.py", "07_joint_inverse_dynamics.py", "08_adaptive.py")


@pytest.fixture(scope="module")
def outputs(tmp_path_factory):
    folder = tmp_path_factory.mktemp("examples")
    env = {**os.environ, "PYTHONIOENCODING": "utf-8", "MPLBACKEND": "Agg"}
    commands = {script: ([str(ROOT / "examples" / script)], folder) for script in SCRIPTS}
    done = run_at_once(commands, env, timeout=300)
    return folder, {script: (c.returncode, c.stdout, c.stderr) for script, c in done.items()}


def _numbers(line: str) -> np.ndarray:
    return np.array([float(x) for x in re.findall(r"-?\d+\.\d+(?:e-?\d+)?", line)])


def _line(out: str, start: str) -> str:
    return next(row for row in out.splitlines() if row.strip().startswith(start))


@pytest.mark.parametrize("script", SCRIPTS)
def test_example_runs(outputs, script):
    status, _, err = outputs[1][script]
    assert status == 0, err


def test_06_sag_matches_g_over_kp(outputs):
    _, out, _ = outputs[1]["06_joint_pd.py"]
    predicted = _numbers(_line(out, "predicted sag"))[-1]
    simulated = _numbers(_line(out, "simulated sag"))[-1]
    assert predicted == pytest.approx(47.8728 / 400, abs=1e-5)
    assert simulated == pytest.approx(predicted, abs=1e-5)


def test_07_end_stops_hold_d2_at_its_limit(outputs):
    _, out, _ = outputs[1]["07_joint_inverse_dynamics.py"]
    assert "d2 beyond its upper limit 0.1498 m" in out
    np.testing.assert_allclose(_numbers(_line(out, "with end stops")), [0.2, 0.1498, -0.2])


def test_08_prints_true_and_estimated_parameters(outputs):
    _, out, _ = outputs[1]["08_adaptive.py"]
    assert "parameters ['I', 'F', 'G']" in out and "parameters ['m_1', 'm_2', 'm_3']" in out
    np.testing.assert_allclose(_numbers(_line(out, "theta     =")), [0.2403, 0.5, 5.886])


def test_scopes_written(outputs):
    folder = outputs[0] / "examples-out"  # the default: a folder of their own
    names = (
        "joint_pd_gravity",
        "joint_pd_no_gravity",
        "joint_pd_sine",
        "joint_inverse_dynamics",
        "joint_inverse_dynamics_mismatch",
        "adaptive_1dof",
        "adaptive_ppp",
    )
    for name in names:
        for suffix in (".npz", ".json", ".png"):
            assert (folder / f"{name}{suffix}").stat().st_size > 0
