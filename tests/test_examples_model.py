"""The examples of report sections 1-5 and ``ppp-pin model`` run and print the report's numbers.

The expected strings are the report's own results (corrected where docs/errata.md says so),
not copies of a run. The scripts run as subprocesses, all started at once to keep this fast.
"""

from __future__ import annotations

import json
import os
import subprocess

import numpy as np
import pytest
from _examples import ROOT, run_at_once

from ppp_pin import modelinfo

EXPECTED = {
    "examples/01_kinematics.py": [
        "d2 - 0.1498",
        "d1 = x - 0.2, d2 = z - 0.2502, d3 = y - 0.2",
        "forward(q) = [0.3 0.1 0.3]",
        "branch +1: [0.5 0.5 0.5] pi (rebuild R_E: True)",
        "branch -1: [-0.5 -0.5 -0.5] pi (rebuild R_E: True)",
    ],
    "examples/02_kinetic_potential_energy.py": [
        "m1 = 2.88 kg",
        "m3 = 2 kg",
        "p_l3 = [ d1 + 0.2  d3  d2 + 0.2502 ]",
        "T = 3.88 ḋ1² + 2.44 ḋ2² + ḋ3²",
        "47.8728 d2 + 27.511164",
    ],
    "examples/03_lagrangian.py": ["[ 4.88 d̈2 + 47.8728 ]", "[ 47.8728 ]", "57.6328"],
    "examples/04_rne.py": ["tau_1 = 7.7600 dd1", "tau_2 = 4.8800 dd2 + 47.8728", "B:    True"],
    "examples/05_operational_space.py": ["46.8968", "[ u_e3 + 4.88 ẍ3 + 47.8728 ]"],
    "-m ppp_pin model": [
        "B_T_0",
        "[  0  -1  0  0.4 ]",
        "d2 = z - 0.2502",
        "d3 = y - 0.2",
        "(pi/2, pi/2, pi/2)",
        "(-pi/2, -pi/2, -pi/2)",
        "T = 3.88 ḋ1² + 2.44 ḋ2² + ḋ3²",
        "U = 47.8728 d2 + 27.511164",
        "[ 4.88 d̈2 + 47.8728 ]",
        "[ u_e3 + 4.88 ẍ3 + 47.8728 ]",
    ],
    "-m ppp_pin model --json": [],
}


@pytest.fixture(scope="module")
def outputs(tmp_path_factory) -> dict[str, subprocess.CompletedProcess]:
    env = {**os.environ, "PYTHONIOENCODING": "utf-8", "MPLBACKEND": "Agg"}
    # `python -m` puts the working directory first on sys.path: run it away from the
    # repository so that the installed package is the one tested, as for the examples.
    elsewhere = tmp_path_factory.mktemp("cwd")
    commands = {}
    for command in EXPECTED:
        module = command.startswith("-m")
        args = command.split() if module else [str(ROOT / command)]
        commands[command] = (args, elsewhere if module else ROOT)
    return run_at_once(commands, env, timeout=120)


@pytest.mark.parametrize("command", sorted(EXPECTED))
def test_script_runs_and_prints_the_report_numbers(outputs, command):
    result = outputs[command]
    assert result.returncode == 0, result.stderr
    for text in EXPECTED[command]:
        assert text in result.stdout, f"{text!r} missing from the output of {command}"


def test_model_json_is_the_report_data(outputs):
    sections = json.loads(outputs["-m ppp_pin model --json"].stdout)
    assert sections == json.loads(json.dumps(modelinfo.model_sections()))
    m1, m2, m3 = 8000 * 0.36e-3, 8000 * 0.36e-3, 8000 * 0.25e-3  # report §2.1
    assert sections["kinetic_energy"]["masses"] == pytest.approx([m1, m2, m3])
    np.testing.assert_allclose(
        sections["lagrangian"]["B"], np.diag([m1 + m2 + m3, m2 + m3, m3]), atol=1e-12
    )
    assert sections["lagrangian"]["C"] == [[0.0] * 3] * 3
    assert sections["lagrangian"]["g"] == pytest.approx([0, 9.81 * (m2 + m3), 0])
    assert sections["lagrangian"]["tau"] == [
        "7.76*d1_ddot",
        "4.88*d2_ddot + 47.8728",
        "2*d3_ddot",
    ]
    np.testing.assert_allclose(sections["rne"]["B"], sections["lagrangian"]["B"], atol=1e-12)
    assert sections["rne"]["g"] == pytest.approx(sections["lagrangian"]["g"])
    assert sections["inverse_kinematics"]["closed_form"] == {
        "d1": "x - 0.2",
        "d2": "z - 0.2502",
        "d3": "y - 0.2",
    }
    operational = sections["operational_space"]
    np.testing.assert_allclose(operational["B_A"], np.diag([m1 + m2 + m3, m3, m2 + m3]), atol=1e-12)
    assert operational["g_A"] == pytest.approx([0, 0, 9.81 * (m2 + m3)])
    np.testing.assert_allclose(
        operational["pinocchio_at_q0"]["B_A"], operational["B_A"], atol=1e-12
    )
    assert operational["pinocchio_at_q0"]["g_A"] == pytest.approx(operational["g_A"])
    assert sections["direct_kinematics"]["symbolic"]["B_T_0"] == [
        [0, 0, 1, 0],
        [-1, 0, 0, 0],
        [0, -1, 0, 0.4],
        [0, 0, 0, 1],
    ]
    assert sections["direct_kinematics"]["symbolic"]["B_T_E"][1][3] == "d3 + 0.2"
    assert sections["potential_energy"]["U"] == "47.8728*d2 + 27.511164"
    assert sections["kinetic_energy"]["B_rotational"] == [[0.0] * 3] * 3


def test_render_text_lays_out_every_section():
    text = modelinfo.render_text(modelinfo.model_sections())
    headings = ["1.2 DH table", "1.3 Direct", "1.4 Inverse", "1.5 Differential", "2.1 Kinetic"]
    headings += ["2.2 Potential", "3.2 Lagrangian", "4.2 RNE", "5.2 Operational"]
    positions = [text.index(heading) for heading in headings]
    assert positions == sorted(positions)
