"""Report sections 1-5 for any serial robot: the symbolic model against CRBA/RNEA, every IK
solution against FK and an independent closed form, and ``ppp-pin model --robot``."""

from __future__ import annotations

import json

import numpy as np
import pinocchio as pin
import pytest
import sympy as sp

from ppp_pin import cli, dynamics, ik, kinematics, modelinfo, robots, symbolic
from ppp_pin.cards import card_to_urdf, load_card
from ppp_pin.robot import data_dir

RNG = np.random.default_rng(1405)


@pytest.fixture(scope="module", params=["rrp", "rpr"])
def derived(request):
    robot = robots.resolve_robot(request.param)
    return robot, symbolic.derive_chain(robot, {"B_T_E": "ee"})


def _numeric(expr, chain):
    symbols = [*chain.q, *chain.dq]
    return sp.lambdify(symbols, sp.Matrix(expr), "numpy")


def _random_state(robot):
    return RNG.uniform(robot.q_lower, robot.q_upper), RNG.normal(size=robot.nv)


def test_symbolic_model_matches_crba_and_rnea(derived):
    robot, chain = derived
    B, g = _numeric(chain.B, chain), _numeric(chain.g, chain)
    C_dq = _numeric(chain.C @ chain.dq, chain)
    J_A = _numeric(chain.J_A, chain)
    T_E = _numeric(chain.transforms["B_T_E"], chain)
    for _ in range(10):
        q, dq = _random_state(robot)
        args = [*q, *dq]
        np.testing.assert_allclose(B(*args), pin.crba(robot.model, robot.data, q), atol=1e-9)
        zero = np.zeros(robot.nv)
        g_rnea = pin.rnea(robot.model, robot.data, q, zero, zero)
        np.testing.assert_allclose(np.ravel(g(*args)), g_rnea, atol=1e-9)
        C_dq_rnea = pin.rnea(robot.model, robot.data, q, dq, zero) - g_rnea
        np.testing.assert_allclose(np.ravel(C_dq(*args)), C_dq_rnea, atol=1e-9)
        np.testing.assert_allclose(
            J_A(*args), kinematics.geometric_jacobian(robot, q)[:3], atol=1e-12
        )
        np.testing.assert_allclose(T_E(*args), kinematics.forward(robot, q), atol=1e-12)
        U = float(chain.U.subs(dict(zip(chain.q, q))))
        assert pytest.approx(dynamics.potential_energy(robot, q), abs=1e-9) == U


def test_symbolic_operational_space_matches_the_numeric_formulas(derived):
    robot, chain = derived
    B_A, g_A = _numeric(chain.B_A, chain), _numeric(chain.g_A, chain)
    checked = 0
    while checked < 5:
        q, dq = _random_state(robot)
        if np.linalg.svd(kinematics.geometric_jacobian(robot, q)[:3])[1][-1] < 0.05:
            continue  # keep away from the singularities
        numeric = dynamics.operational_space(robot, q, np.zeros(robot.nv))
        args = [*q, *dq]
        np.testing.assert_allclose(B_A(*args), numeric.B_A, rtol=1e-8, atol=1e-9)
        np.testing.assert_allclose(np.ravel(g_A(*args)), numeric.g_A, rtol=1e-8, atol=1e-9)
        checked += 1


def test_skew_symmetry_of_B_dot_minus_2C(derived):
    robot, chain = derived
    B_dot = sum((sp.diff(chain.B, qi) * dqi for qi, dqi in zip(chain.q, chain.dq)), sp.zeros(3))
    N = _numeric(B_dot - 2 * chain.C, chain)
    for _ in range(5):
        q, dq = _random_state(robot)
        value = N(*q, *dq)
        np.testing.assert_allclose(value, -value.T, atol=1e-9)


# --- inverse kinematics -------------------------------------------------------------------


def _in_box(robot, q):
    return np.all(q >= robot.q_lower - 1e-9) and np.all(q <= robot.q_upper + 1e-9)


def test_rrp_has_its_two_elbow_solutions():
    robot = robots.resolve_robot("rrp")
    q_true = np.array([0.5, 1.0, 0.1])
    x, y, z = kinematics.forward(robot, q_true)[:3, 3]
    solutions = ik.inverse_all(robot, [x, y, z])
    # Closed form of the SCARA (a1 = 0.35, a2 = 0.3, column 0.4 m, quill down).
    a1, a2 = 0.35, 0.3
    c2 = (x * x + y * y - a1 * a1 - a2 * a2) / (2 * a1 * a2)
    expected = []
    for q2 in (np.arccos(c2), -np.arccos(c2)):
        q1 = np.arctan2(y, x) - np.arctan2(a2 * np.sin(q2), a1 + a2 * np.cos(q2))
        expected.append([q1, q2, 0.4 - z])
    expected.sort()
    assert len(solutions) == 2
    np.testing.assert_allclose(np.array(solutions), np.array(expected), atol=1e-7)


@pytest.mark.parametrize("name", ["rrp", "rpr", "ur5", "link1dof"])
def test_every_ik_solution_reaches_the_target_inside_the_box(name):
    robot = robots.resolve_robot(name)
    for _ in range(3):
        q = RNG.uniform(robot.q_lower, robot.q_upper)
        target = kinematics.forward(robot, q)[:3, 3]
        solutions = ik.inverse_all(robot, target, starts=16)
        assert solutions, "the configuration the target came from is a solution"
        if robot.nv <= 3:  # finitely many solutions: the one the target came from is found
            assert any(np.allclose(solution, q, atol=1e-6) for solution in solutions)
        for solution in solutions:
            assert _in_box(robot, solution)
            reached = kinematics.forward(robot, solution)[:3, 3]
            np.testing.assert_allclose(reached, target, atol=1e-8)
        for i, first in enumerate(solutions):
            for second in solutions[i + 1 :]:
                assert np.max(np.abs(first - second)) > 1e-3


def test_ppp_ik_is_the_closed_form():
    robot = robots.resolve_robot("ppp")
    target = np.array([0.3, 0.1, 0.3])
    solutions = ik.inverse_all(robot, target)
    assert len(solutions) == 1
    np.testing.assert_allclose(solutions[0], kinematics.inverse(robot, target), atol=1e-12)


def test_unreachable_target_has_no_solution():
    assert ik.inverse_all(robots.resolve_robot("rrp"), [2.0, 0.0, 0.3]) == []
    assert ik.inverse_all(robots.resolve_robot("ppp"), [5.0, 0.0, 0.3]) == []


# --- model sections and the command line --------------------------------------------------


def _run(capsys, *argv):
    status = cli.main(list(argv))
    out = capsys.readouterr()
    return status, out.out, out.err


@pytest.fixture(scope="module")
def ppp_sections():
    return modelinfo.model_sections()


def test_model_json_of_the_rrp_at_q(capsys, ppp_sections):
    q = [0.5, 1.0, 0.1]
    status, out, _ = _run(capsys, "model", "--robot", "rrp", "--q", "0.5,1.0,0.1", "--json")
    assert status == 0
    sections = json.loads(out)
    assert sections["q"] == q
    for key, section in ppp_sections.items():
        assert key in sections
        if isinstance(section, dict):
            assert set(section) <= set(sections[key]), key
    robot = robots.resolve_robot("rrp")
    np.testing.assert_allclose(sections["rne"]["B"], dynamics.mass_matrix(robot, q), atol=1e-11)
    np.testing.assert_allclose(sections["rne"]["g"], dynamics.gravity(robot, q), atol=1e-11)
    numeric = dynamics.operational_space(robot, q, np.zeros(3))
    at_q = sections["operational_space"]["pinocchio_at_q0"]
    np.testing.assert_allclose(at_q["B_A"], numeric.B_A, atol=1e-9)
    np.testing.assert_allclose(at_q["g_A"], numeric.g_A, atol=1e-9)
    card = load_card(data_dir() / "rrp.toml")
    rows = sections["dh_table"]["rows"]
    assert [row["joint"] for row in rows] == card.joint_names
    assert [row["a"] for row in rows] == [joint.a for joint in card.joints]
    assert len(sections["inverse_kinematics"]["solutions"]) == 2
    assert sections["lagrangian"]["B"][0][0].count("cos(q2)") == 1


def test_model_default_q_is_zero_inside_else_the_middle_off_a_singularity(capsys):
    robot = robots.resolve_robot("rrp")
    base = modelinfo.default_q(robot)
    assert base.tolist() == [0.0, 0.0, 0.125]  # d3 in [0, 0.25]: 0 is not inside
    # the stretched arm (q2 = 0) is singular: the model moves every joint by one step
    assert np.linalg.matrix_rank(kinematics.geometric_jacobian(robot, base)[:3]) == 2
    status, out, _ = _run(capsys, "model", "--robot", "rrp", "--json")
    assert status == 0
    sections = json.loads(out)
    assert sections["q"] == [0.3, 0.3, 0.15]  # + 0.3 rad, + a tenth of d3's 0.25 m range
    assert "is singular" in sections["q_choice"] and "sigma_min = 0" in sections["q_choice"]
    assert np.linalg.svd(kinematics.geometric_jacobian(robot, sections["q"])[:3])[1][-1] > 0.01
    assert isinstance(sections["operational_space"]["pinocchio_at_q0"], dict)  # B_A at q


def test_model_text_of_a_six_joint_arm_skips_the_symbolic_parts(capsys):
    status, out, _ = _run(capsys, "model", "--robot", "ur5")
    assert status == 0
    assert "skipped: the symbolic derivation is done for up to 4 moving joints" in out
    assert "Joint table of the URDF" in out and "4.2 RNE" in out


def test_model_of_the_ppp_by_name_is_the_report(capsys, ppp_sections):
    status, out, _ = _run(capsys, "model", "--robot", "ppp", "--json")
    assert status == 0
    assert json.loads(out) == json.loads(json.dumps(ppp_sections))


def test_model_of_the_ppp_at_q(capsys):
    q = [0.1, 0.0, 0.05]
    status, out, _ = _run(capsys, "model", "--robot", "ppp", "--q", "0.1,0,0.05", "--json")
    assert status == 0
    sections = json.loads(out)
    assert sections["q"] == q
    robot = robots.resolve_robot("ppp")
    T = kinematics.forward(robot, q)
    np.testing.assert_allclose(
        sections["inverse_kinematics"]["ee_position_at_q0"], T[:3, 3], atol=1e-12
    )
    # B and g of the PPP are constant, the frames move with q: B_T_E at q is FK at q.
    np.testing.assert_allclose(
        sections["direct_kinematics"]["at_q0_pinocchio"]["B_T_E"], T, atol=1e-12
    )
    assert "at q = (0.1, 0, 0.05)" in sections["rne"]["source"]


def test_model_bad_usage(capsys):
    assert _run(capsys, "model", "--robot", "rrp", "--q", "1,2")[0] == 2
    assert _run(capsys, "model", "--robot", "rrp", "--q", "a,b,c")[0] == 2
    status, _, err = _run(capsys, "model", "--robot", "scara")
    assert status == 2 and "not a built-in robot (ppp, link1dof, rrp, rpr, ur5, panda)" in err
    status, _, err = _run(capsys, "list", "--robot", "no/such.urdf")
    assert status == 2 and "'no/such.urdf'" in err
    assert _run(capsys, "urdf", "no/such.toml")[0] == 2
    status, _, err = _run(capsys, "model", "--robot", "rrp", "--ee", "tool9")
    assert status == 2 and "frames are" in err


def test_robots_and_urdf_commands(capsys, tmp_path):
    status, out, _ = _run(capsys, "robots")
    assert status == 0
    assert [line.split()[0] for line in out.splitlines()] == list(robots.builtin_robots())
    target = tmp_path / "rpr.urdf"
    status, out, _ = _run(capsys, "urdf", str(data_dir() / "rpr.toml"), "-o", str(target))
    assert status == 0
    assert target.read_text() == card_to_urdf(load_card(data_dir() / "rpr.toml"))
    bad = tmp_path / "bad.toml"
    bad.write_text("name = 'x'\n[[joints]]\nname = 'j'\ntype = 'screw'\n")
    status, _, err = _run(capsys, "urdf", str(bad))
    assert status == 2 and "joints[0] lacks the key 'limits'" in err


def test_continuous_joint_is_derived_in_its_angle(tmp_path):
    path = tmp_path / "continuous.urdf"
    text = (data_dir() / "link1dof.urdf").read_text()
    path.write_text(text.replace('type="revolute"', 'type="continuous"', 1))
    robot = robots.resolve_robot(path)
    assert (robot.nq, robot.nv) == (2, 1)
    chain = symbolic.derive_chain(robot, {"B_T_E": "ee"})
    B, g = _numeric(chain.B, chain), _numeric(chain.g, chain)
    for theta in RNG.uniform(-np.pi, np.pi, 5):
        np.testing.assert_allclose(B(theta, 0.0), dynamics.mass_matrix(robot, [theta]), atol=1e-9)
        g_rnea = dynamics.gravity(robot, [theta])
        np.testing.assert_allclose(np.ravel(g(theta, 0.0)), g_rnea, atol=1e-9)
