"""A student's robot (issue 21) and the time bound of ``ppp-pin model`` (issue 25): a
hand-written 3-R URDF with general axes, a URDF without masses, the model at (q, q̇)."""

from __future__ import annotations

import json
import multiprocessing

import numpy as np
import pinocchio as pin
import pytest

from ppp_pin import cli, kinematics, robots, symbolic

RNG = np.random.default_rng(2125)

# Three revolute joints about z, y, z with unit masses, as a student writes it by hand.
ARM = """<robot name="arm">
  <link name="base"/>
  <link name="l1"><inertial><mass value="1"/>
    <inertia ixx="1" iyy="1" izz="1" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <link name="l2"><inertial><origin xyz="0.2 0 0"/><mass value="1"/>
    <inertia ixx="1" iyy="1" izz="1" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <link name="l3"><inertial><origin xyz="0.2 0 0"/><mass value="1"/>
    <inertia ixx="1" iyy="1" izz="1" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <link name="ee"/>
  <joint name="j1" type="revolute"><parent link="base"/><child link="l1"/>
    <axis xyz="0 0 1"/><limit lower="-3" upper="3" effort="10" velocity="1"/></joint>
  <joint name="j2" type="revolute"><parent link="l1"/><child link="l2"/>
    <origin xyz="0 0 0.3"/><axis xyz="0 1 0"/>
    <limit lower="-3" upper="3" effort="10" velocity="1"/></joint>
  <joint name="j3" type="revolute"><parent link="l2"/><child link="l3"/>
    <origin xyz="0.4 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-3" upper="3" effort="10" velocity="1"/></joint>
  <joint name="tip" type="fixed"><parent link="l3"/><child link="ee"/>
    <origin xyz="0.3 0 0"/></joint>
</robot>
"""


def _model_json(capsys, *argv):
    status = cli.main(["model", *argv, "--json"])
    out = capsys.readouterr()
    assert status == 0, out.err
    return json.loads(out.out)


def test_general_3r_arm_answers_with_the_numbers_and_names_the_skipped_parts(capsys, tmp_path):
    path = tmp_path / "arm.urdf"
    path.write_text(ARM)
    # 3 s cannot hold its symbolic operational space (minutes of sympy): it is skipped, named
    sections = _model_json(capsys, "--robot", str(path), "--symbolic-budget", "3")
    assert not multiprocessing.active_children()  # the derivation's process is gone
    skipped = sections["robot"]["symbolic_skipped"]
    assert "operational" in skipped and "operational_coriolis" in skipped
    assert "not derived" in sections["robot"]["symbolic"]
    assert "B_A and g_A" in sections["robot"]["symbolic"]
    assert "budget of 3 s" in sections["operational_space"]["B_A"]
    # the numeric sections are all there, and right (CRBA, RNEA, FK written independently)
    robot = robots.resolve_robot(path)
    q = np.array(sections["q"])
    np.testing.assert_allclose(sections["rne"]["B"], pin.crba(robot.model, robot.data, q),
                               atol=1e-11)  # fmt: skip
    c1, s1, c2, s2, c3, s3 = np.cos(q[0]), np.sin(q[0]), np.cos(q[1]), np.sin(q[1]), \
        np.cos(q[2]), np.sin(q[2])  # fmt: skip
    # p_E = Rz(q1) [Tz(0.3) Ry(q2) (0.4 x + Rz(q3) 0.3 x)]
    r = np.array([0.4 + 0.3 * c3, 0.3 * s3, 0.0])
    r = np.array([c2 * r[0] + s2 * r[2], r[1], -s2 * r[0] + c2 * r[2] + 0.3])
    p = np.array([c1 * r[0] - s1 * r[1], s1 * r[0] + c1 * r[1], r[2]])
    np.testing.assert_allclose(sections["inverse_kinematics"]["target"], p, atol=1e-11)
    assert isinstance(sections["operational_space"]["pinocchio_at_q0"], dict)


def test_budget_keeps_the_stages_it_finished():
    robot = robots.resolve_robot("rpr")
    full = symbolic.derive_chain(robot, {"B_T_E": "ee"})
    bounded = symbolic.derive_chain(robot, {"B_T_E": "ee"}, budget=60.0)
    assert not bounded.skipped
    for field in ("B", "C", "g", "J_A", "B_A", "g_A", "C_A_xdot"):
        assert getattr(bounded, field) == getattr(full, field), field
    assert not multiprocessing.active_children()


def test_bad_budget_is_bad_usage(capsys, tmp_path):
    for command in ("model", "report"):
        for value in ("0", "-1", "abc", "nan"):
            argv = [command, "--robot", "rrp", "--symbolic-budget", value]
            assert cli.main(argv + (["--out", str(tmp_path)] if command == "report" else [])) == 2
            assert "--symbolic-budget takes seconds > 0" in capsys.readouterr().err
    assert not any(tmp_path.iterdir())  # refused before anything ran


def test_report_budget_reaches_the_report(tmp_path, monkeypatch):
    """``report --symbolic-budget S`` is the budget :func:`ppp_pin.report.build_report`
    derives sections 1-5 within (its ``symbolic_budget``; 'inf': None)."""
    from ppp_pin import report

    seen = []

    def recording(*args, **kwargs):
        seen.append(kwargs["symbolic_budget"])
        raise RuntimeError("stop before running anything")

    monkeypatch.setattr(report, "build_report", recording)
    for value, expected in (("2.5", 2.5), ("inf", None)):
        argv = ["--debug", "report", "--robot", "rrp", "--symbolic-budget", value,
                "--out", str(tmp_path)]
        with pytest.raises(RuntimeError, match="stop before"):
            cli.main(argv)
        assert seen[-1] == expected


def test_massless_urdf_gives_its_kinematics_and_says_why_no_dynamics(capsys, tmp_path):
    path = tmp_path / "massless.urdf"
    text = ARM
    for index in (1, 2, 3):
        start = text.index(f'<link name="l{index}">') + len(f'<link name="l{index}">')
        text = text[:start] + text[text.index("</link>", start):]
    path.write_text(text)
    sections = _model_json(capsys, "--robot", str(path))
    robot = robots.resolve_robot(path, kinematics_only=True)
    q = sections["q"]
    np.testing.assert_allclose(
        sections["differential_kinematics"]["geometric_jacobian_at_q0"],
        kinematics.geometric_jacobian(robot, q), atol=1e-12,
    )
    assert sections["direct_kinematics"]["symbolic"]["B_T_E"]
    assert sections["inverse_kinematics"]["solutions"]
    for section, key in (("kinetic_energy", "B"), ("lagrangian", "C"), ("rne", "g"),
                         ("operational_space", "B_A"), ("operational_space", "pinocchio_at_q0")):
        reason = sections[section][key]
        assert reason.startswith("not given") and "<inertial>" in reason, (section, key)
    # run refuses the dynamics with the same reason
    assert cli.main(["run", "joint_pd_gravity", "--robot", str(path)]) == 1
    assert "none has mass" in capsys.readouterr().err


def test_negative_q_in_either_spelling_and_dq(capsys):
    a = _model_json(capsys, "--robot", "rpr", "--q", "-0.5,0.1,0.2", "--dq", "-0.1,0.1,0.1")
    b = _model_json(capsys, "--robot", "rpr", "--q=-0.5,0.1,0.2", "--dq=-0.1,0.1,0.1")
    assert a["q"] == b["q"] == [-0.5, 0.1, 0.2] and a["dq"] == [-0.1, 0.1, 0.1]
    robot = robots.resolve_robot("rpr")
    q, dq = np.array(a["q"]), np.array(a["dq"])
    zero = np.zeros(3)
    C_dq = pin.rnea(robot.model, robot.data, q, dq, zero) - pin.rnea(
        robot.model, robot.data, q, zero, zero)
    np.testing.assert_allclose(a["rne"]["C_dq"], C_dq, atol=1e-11)
    assert np.abs(C_dq).max() > 1e-4  # not the q̇ = 0 of before
    np.testing.assert_allclose(a["rne"]["n"], pin.rnea(robot.model, robot.data, q, dq, zero),
                               atol=1e-11)  # fmt: skip
    h = 1e-6  # J̇_A q̇ = d/dt J_A(q + t q̇) q̇ at t = 0, central differences
    J = [kinematics.geometric_jacobian(robot, q + s * h * dq)[:3] for s in (1, -1)]
    at_q = a["operational_space"]["pinocchio_at_q0"]
    np.testing.assert_allclose(at_q["J_A_dot_dq"], (J[0] - J[1]) @ dq / (2 * h), atol=1e-7)


def test_debug_before_or_after_the_command(capsys):
    assert cli.main(["robots", "--debug"]) == 0
    assert cli.main(["--debug", "robots"]) == 0


def test_report_page_at_q_shows_b_a_and_every_ik_solution(tmp_path):
    from ppp_pin import dynamics, ik, report

    q = [0.5, -1.0, 0.1]
    outcome = report.build_report(
        tmp_path, progress=False, robot="rrp", animate=False, workers=1, names=[], q=q
    )
    page = outcome.index.read_text()
    robot = robots.resolve_robot("rrp")
    B_A = dynamics.operational_space(robot, q, np.zeros(3)).B_A
    section = page[page.index('id="s5-2"'):]
    assert "B_A(q)" in section and f"{B_A[0, 0]:.6g}" in section
    target = kinematics.forward(robot, q)[:3, 3]
    solutions = ik.inverse_all(robot, target)
    ik_part = page[page.index('id="s1-4"'):page.index('id="s1-5"')]
    assert f"{len(solutions)} solution(s)" in ik_part
    for solution in solutions:
        assert f"{solution[1]:.6g}" in ik_part
    assert "J (q = (0.5, -1, 0.1))" in page


def _evaluate(text, values):
    import sympy as sp

    return float(sp.sympify(text).subs(values))


def test_printed_expressions_are_combined_and_equal_their_exact_values(capsys):
    import sympy as sp

    sections = _model_json(capsys, "--robot", "rrp", "--symbolic-budget", "60")
    B_T_E = sections["direct_kinematics"]["symbolic"]["B_T_E"]
    assert B_T_E[0][0] == "cos(q1 + q2)"  # not cos(q1)*cos(q2) - sin(q1)*sin(q2)
    assert B_T_E[0][3] == "0.35*cos(q1) + 0.3*cos(q1 + q2)"  # the card's 0.35 and 0.3, exact
    full = sections["full_precision"]
    robot = robots.resolve_robot("rrp")
    names = [sp.Symbol(n) for n in robot.joint_names]  # as sympify reads them
    for _ in range(5):
        q = RNG.uniform(robot.q_lower, robot.q_upper)
        values = dict(zip(names, q))
        B = np.array([[_evaluate(e, values) if isinstance(e, str) else e for e in row]
                      for row in sections["lagrangian"]["B"]])  # fmt: skip
        B_exact = np.array([[_evaluate(e, values) for e in row] for row in full["B"]])
        np.testing.assert_allclose(B_exact, pin.crba(robot.model, robot.data, q), atol=1e-9)
        np.testing.assert_allclose(B, B_exact, rtol=1e-5, atol=1e-5)  # 6 significant digits
        g = [_evaluate(e, values) if isinstance(e, str) else e for e in sections["lagrangian"]["g"]]
        zero = np.zeros(3)
        np.testing.assert_allclose(g, pin.rnea(robot.model, robot.data, q, zero, zero),
                                   rtol=1e-5, atol=1e-5)  # fmt: skip
        T = np.array([[_evaluate(e, values) if isinstance(e, str) else e for e in row]
                      for row in B_T_E])  # fmt: skip
        np.testing.assert_allclose(T, kinematics.forward(robot, q), atol=1e-12)


def test_numbers_are_printed_short_or_exact():
    import sympy as sp

    q1, q2, x = sp.symbols("q1 q2 x", real=True)
    assert symbolic.to_text(sp.Rational("0.55997519174415") * x, unicode=False) == "0.559975*x"
    assert symbolic.to_text(sp.Rational("27.511164") + x, unicode=False) == "x + 27.511164"
    assert symbolic.to_text(sp.pi / 2 + x, unicode=False) == "x + pi/2"
    assert symbolic.to_text(x**sp.Rational(1, 2) / 3, unicode=False) == "0.333333*sqrt(x)"
    expanded = sp.cos(q1) * sp.cos(q2) - sp.sin(q1) * sp.sin(q2)
    assert symbolic.to_text(expanded, unicode=False) == "cos(q1 + q2)"


def test_symbolic_operational_coriolis_term_equals_the_numeric_formula():
    import sympy as sp

    from ppp_pin import dynamics

    robot = robots.resolve_robot("rpr")
    chain = symbolic.derive_chain(robot, {"B_T_E": "ee"})
    dx = sp.symbols("x1_dot x2_dot x3_dot", real=True)
    C_A_xdot = sp.lambdify([*chain.q, *dx], chain.C_A_xdot, "numpy")
    checked = 0
    while checked < 4:
        q, dq = RNG.uniform(robot.q_lower, robot.q_upper), RNG.normal(size=3)
        J = kinematics.geometric_jacobian(robot, q)[:3]
        if np.linalg.svd(J, compute_uv=False)[-1] < 0.05:
            continue  # away from the singularities
        expected = dynamics.operational_space(robot, q, dq).C_A_xdot
        np.testing.assert_allclose(np.ravel(C_A_xdot(*q, *(J @ dq))), expected, atol=1e-9)
        checked += 1
