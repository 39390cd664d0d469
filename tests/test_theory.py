"""The closed-loop theory beside a run (ppp_pin.theory): the run line and the page's table."""

from __future__ import annotations

import numpy as np

from ppp_pin import analysis, experiments, theory
from ppp_pin.cli import main


def _measured_settling(t: np.ndarray, error: np.ndarray) -> float:
    """The first sample after the last one where |e| exceeds 2 % of |e(0)| (written here)."""
    size = np.linalg.norm(error, axis=1)
    outside = np.flatnonzero(size > 0.02 * size[0])
    return float(t[outside[-1] + 1])


def test_an_unsaturated_set_point_run_agrees_with_its_theory():
    """Joint PD + g with no torque limit is linear on the PPP: the run and its linear theory
    agree; the measured settling time is the run's own, by the 2 % rule written above, and the
    predicted one is the linear loop's (its eigenvalues are tested against the roots of
    b_i s² + Kd s + Kp in tests/test_analysis.py)."""
    overrides = {"torque_limit": 1e9}
    result = experiments.run("joint_pd_gravity", **overrides)
    found = analysis.beside(result, overrides)
    assert found.comparison.agrees and found.comparison.verdict == "agrees"
    error = result.sim.q - np.asarray(result.config.q_d)
    measured = _measured_settling(result.sim.t, error)
    assert abs(found.comparison.measured_settling_time - measured) <= 1e-12
    # the prediction (the linear loop's own response) within 5 % + 2 dt of the measurement
    assert abs(found.comparison.predicted_settling_time - measured) <= 0.05 * measured + 2e-3
    assert "verdict: agrees" in found.line()


def test_a_saturated_run_is_not_comparable_and_says_why():
    result = experiments.run("joint_pd_gravity")
    line = analysis.beside(result).line()
    assert "not comparable" in line and "saturation" in line


def test_the_run_command_prints_the_theory_line(tmp_path, capsys):
    command = ["run", "joint_pd_gravity", "--out", str(tmp_path), "--set", "torque_limit=1e9"]
    assert main(command) == 0
    out = capsys.readouterr().out
    assert "theory: settling (2 %): predicted" in out and "verdict: agrees" in out


def test_the_page_fragment_has_the_table_and_the_pole_plot():
    result = experiments.run("compliance_contact")
    fragment = theory.html(result)
    assert "<table>" in fragment and "predicted" in fragment and "measured" in fragment
    assert '<figure class="poles"' in fragment and "<svg" in fragment  # the pole plot, inline
    assert "Re s [1/s]" in fragment and "Re z" in fragment  # both planes, labelled
    assert "not comparable" in fragment  # saturated at the start, contact switching
