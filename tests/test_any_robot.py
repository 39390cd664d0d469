"""The report's experiment families on other robots (issue 14 item 4).

Every check is against theory computed from the gains the result records (its ``controller``
and ``environment`` in NAME.json) and from Pinocchio's CRBA/RNEA evaluated here, never against
numbers copied from a run.
"""

from __future__ import annotations

import json
import re

import numpy as np
import pinocchio as pin
import pytest
from _motion import assert_equations_of_motion

from ppp_pin import envelope, experiments
from ppp_pin.cli import main
from ppp_pin.errors import ExperimentError
from ppp_pin.experiments import derived
from ppp_pin.robot import urdf_path
from ppp_pin.robots import builtin_robots, resolve_robot

JOINT_FAMILIES = (
    "joint_pd_gravity",
    "joint_pd_no_gravity",
    "joint_pd_sine",
    "joint_inverse_dynamics",
    "joint_inverse_dynamics_mismatch",
    "adaptive_ppp",
)
TASK_FAMILIES = tuple(name for name in derived.families() if name not in JOINT_FAMILIES)
NO_GRAVITY = ("joint_pd_no_gravity", "operational_pd_no_gravity")


def _cases() -> list[tuple[str, str]]:
    cases = [(robot, name) for robot in ("ppp", "rrp", "rpr") for name in derived.families()]
    cases += [(arm, name) for arm in ("ur5", "panda") for name in JOINT_FAMILIES]
    cases += [("link1dof", name) for name in JOINT_FAMILIES]
    return cases


@pytest.fixture(scope="module")
def robots() -> dict:
    names = ("ppp", "link1dof", "rrp", "rpr", "ur5", "panda")
    return {name: resolve_robot(name) for name in names}


_RUNS: dict = {}


def _run(robots: dict, robot_name: str, name: str):
    """The default derived run of ``name`` on a built-in robot, run once per module."""
    if (robot_name, name) not in _RUNS:
        _RUNS[robot_name, name] = experiments.run(name, robot=robots[robot_name], derive=True)
    return _RUNS[robot_name, name]


@pytest.mark.parametrize(("robot_name", "name"), _cases())
def test_derived_setup_keeps_off_the_limits(robots, robot_name, name):
    """joint_limits="stop": no derived set-up touches a joint limit, and the nominal runs (all
    but the no-gravity variants, see ppp_pin.experiments.derived) stay within the efforts."""
    robot = robots[robot_name]
    result = _run(robots, robot_name, name)
    assert result.sim.settings.joint_limits == "stop"
    assert result.sim.limit_events == ()
    q = result.sim.q
    assert np.all(q >= robot.q_lower - 1e-12) and np.all(q <= robot.q_upper + 1e-12)
    summary = result.summary()
    assert summary["setup"]["rule"].startswith("ppp_pin.experiments.derived")
    if name not in NO_GRAVITY:
        assert not result.sim.saturated, result.notes
    json.dumps(summary, allow_nan=False)


def _rest(result, rows: int = 100) -> np.ndarray:
    """Mean of q over the last ``rows`` samples, after checking the robot is at rest there."""
    assert np.abs(result.sim.dq[-rows:]).max() < 1e-4
    return result.sim.q[-rows:].mean(axis=0)


@pytest.mark.parametrize("robot_name", ["rrp", "rpr", "ur5"])
def test_joint_pd_steady_states(robots, robot_name):
    """PD + g reaches q_d; without g it settles where K_p (q_d − q*) = g(q*) (RNEA's g)."""
    robot = robots[robot_name]
    with_g = _run(robots, robot_name, "joint_pd_gravity")
    q_d = np.asarray(with_g.config.q_d)
    np.testing.assert_allclose(_rest(with_g), q_d, atol=1e-6)
    plain = _run(robots, robot_name, "joint_pd_no_gravity")
    Kp = np.asarray(plain.summary()["controller"]["Kp"])
    q_star = _rest(plain)
    gravity = pin.computeGeneralizedGravity(robot.model, robot.model.createData(), q_star)
    residual = Kp @ (q_d - q_star) - gravity
    assert np.abs(residual).max() < 1e-3 * max(1.0, np.abs(gravity).max())
    assert np.abs(q_d - q_star).max() > 1e-3  # it does settle short where gravity loads


@pytest.mark.parametrize("robot_name", ["rrp", "rpr"])
def test_compliance_contact_balance(robots, robot_name):
    """At rest in contact K_P (x_d − x_e) = K nᵀ(x_e − x_r) n (gains from NAME.json)."""
    result = _run(robots, robot_name, "compliance_contact")
    summary = result.summary()
    Kp = np.asarray(summary["controller"]["Kp"])
    env = summary["environment"]
    n = np.asarray(env["normal"]) / np.linalg.norm(env["normal"])
    x_d, x_r = np.asarray(result.config.x_d), np.asarray(env["rest_position"])
    K = env["stiffness"]
    k_n = n @ Kp @ n
    along = (k_n * (n @ x_d) + K * (n @ x_r)) / (k_n + K)
    x_e = result.sim.x[-100:].mean(axis=0)
    assert abs(n @ x_e - along) < 1e-4
    force = result.sim.h_e[-100:].mean(axis=0) @ n
    assert force > 0.5  # the plane sits across the path: there is contact
    assert abs(force - K * (along - n @ x_r)) < 1e-3 * force + 1e-3


@pytest.mark.parametrize("robot_name", ["rrp", "rpr"])
@pytest.mark.parametrize("name", ["impedance_contact", "admittance_contact"])
def test_impedance_and_admittance_rest_on_the_spring_balance(robots, robot_name, name):
    """After the spline (3 s) the run lasts ten time constants more: it ends at rest, where
    along n K_P (x_d − x_e) = K nᵀ(x_e − x_r) with the final way point x_d (K_Pt for the
    admittance's compliant frame; gains and plane from NAME.json)."""
    result = _run(robots, robot_name, name)
    summary = result.summary()
    gains = summary["controller"]
    Kp = np.asarray(gains["Kpt"] if name.startswith("admittance") else gains["Kp"])
    env = summary["environment"]
    n = np.asarray(env["normal"]) / np.linalg.norm(env["normal"])
    config = result.config
    x_d = np.array([config.x_waypoints[-1], config.y_waypoints[-1], config.z_waypoints[-1]])
    K, x_r = env["stiffness"], np.asarray(env["rest_position"])
    k_n = n @ Kp @ n
    along = (k_n * (n @ x_d) + K * (n @ x_r)) / (k_n + K)
    assert envelope.settled(result.sim)
    _rest(result)
    assert abs(n @ result.sim.x[-1] - along) < 1e-4 * abs(n @ (x_d - x_r))


@pytest.mark.parametrize("robot_name", ["rrp", "rpr"])
@pytest.mark.parametrize("name", ["force_control", "parallel_force_position"])
def test_force_control_reaches_the_desired_force(robots, robot_name, name):
    result = _run(robots, robot_name, name)
    f_d = np.asarray(result.config.f_d)
    n = np.asarray(result.summary()["environment"]["normal"])
    assert n @ f_d > 0.1
    f_e = result.sim.h_e[-100:].mean(axis=0)
    np.testing.assert_allclose(f_e, f_d, atol=1e-3 * np.linalg.norm(f_d))


@pytest.mark.parametrize(
    ("robot_name", "name"), [("rrp", "impedance_contact"), ("rpr", "admittance_contact")]
)
def test_equations_of_motion_in_the_log(robots, robot_name, name):
    """B(q_k) q̈_k + n(q_k, q̇_k) = τ_k − J_P(q_k)ᵀ h_e,k at rows in free motion and in contact
    (semi-implicit Euler: q̈_k = (q̇_{k+1} − q̇_k) / dt), B by CRBA, n by RNEA + damping."""
    robot = robots[robot_name]
    sim = _run(robots, robot_name, name).sim
    contact = np.flatnonzero(np.linalg.norm(sim.h_e, axis=1) > 0)
    assert contact.size > 100
    assert_equations_of_motion(robot, sim, (5, 700, contact[10], contact[contact.size // 2]))


def test_targets_inside_the_box_and_reachable(robots):
    """q_s, q_d inside the box with the stated margin; x_0, x_d are FK of them."""
    robot = robots["rpr"]
    config = experiments.config("operational_pd_gravity", robot=robot)
    setup = config.setup
    lower, upper = np.asarray(setup["box_lower"]), np.asarray(setup["box_upper"])
    span = upper - lower
    for q in (setup["q_start"], setup["q_target"]):
        assert np.all(np.asarray(q) >= lower + 0.2 * span - 1e-12)
        assert np.all(np.asarray(q) <= upper - 0.2 * span + 1e-12)
    data = robot.model.createData()
    for q, x in ((setup["q_start"], config.x_0), (setup["q_target"], config.x_d)):
        pin.framesForwardKinematics(robot.model, data, np.asarray(q))
        np.testing.assert_allclose(data.oMf[robot.ee_frame_id].translation, x, atol=1e-12)


def test_gains_from_the_inertia_bounds(robots):
    """K_p = max(b ω², ĝ / (0.1 r)), K_d = 2 ζ √(K_p b), b = max B_ii over the samples."""
    robot = robots["rrp"]
    setup = experiments.config("joint_pd_gravity", robot=robot).setup
    data = robot.model.createData()
    rng = np.random.default_rng(0)
    lower, upper = np.asarray(setup["box_lower"]), np.asarray(setup["box_upper"])
    span = upper - lower
    inner = rng.uniform(lower + 0.15 * span, upper - 0.15 * span, size=(64, robot.nv))
    samples = np.vstack([inner, setup["q_start"], np.asarray(setup["q_start"]) + 0.2 * span])
    b = np.max([np.diag(pin.crba(robot.model, data, q)) for q in samples], axis=0)
    g = np.max(
        [np.abs(pin.computeGeneralizedGravity(robot.model, data, q)) for q in samples], axis=0
    )
    Kp = np.maximum(b * 10.0**2, g / (0.1 * span))
    np.testing.assert_allclose(setup["joint_Kp"], Kp, rtol=1e-12)
    np.testing.assert_allclose(setup["joint_Kd"], 2 * np.sqrt(Kp * b), rtol=1e-12)


def test_adaptive_columns_are_the_masses_on_the_ppp(robots):
    config = experiments.config("adaptive_ppp", robot=robots["ppp"], derive=True)
    assert config.columns == (0, 10, 20)  # the PPP's torques depend on its masses only


def test_the_ppp_keeps_the_report_setup():
    plain = experiments.run("joint_pd_gravity", duration=0.2)
    named = experiments.run("joint_pd_gravity", robot="ppp", duration=0.2)
    assert experiments.config("compliance_contact", robot="ppp") == experiments.config(
        "compliance_contact"
    )
    for key, value in plain.npz_arrays().items():
        np.testing.assert_array_equal(named.npz_arrays()[key], value)
    assert "setup" not in plain.summary()
    assert experiments.config("adaptive_1dof", robot="link1dof") == experiments.config(
        "adaptive_1dof"
    )


def test_robot_given_as_card_and_urdf_paths():
    card = builtin_robots()["rpr"].card_path()
    by_card = experiments.config("joint_pd_gravity", robot=str(card))
    by_name = experiments.config("joint_pd_gravity", robot="rpr")
    np.testing.assert_allclose(by_card.Kp, by_name.Kp)
    by_urdf = experiments.run("joint_pd_gravity", robot=urdf_path("rpr"), duration=0.1)
    assert by_urdf.summary()["setup"]["robot"].endswith("rpr.urdf")


def test_operational_families_refuse_other_dimensions(robots):
    with pytest.raises(ExperimentError, match=r"m = nv = 3.*nv >= 6.*nv = 1.*rrp, rpr.*ur5"):
        experiments.config("compliance_contact", robot=robots["link1dof"])


def test_arm_experiments_stay_on_their_arm():
    assert experiments.config("ur5_impedance_contact", robot="ur5") == experiments.config(
        "ur5_impedance_contact"
    )
    with pytest.raises(ExperimentError, match="runs on the ur5 only"):
        experiments.config("ur5_impedance_contact", robot="rrp")


def test_cli_run_on_a_robot(tmp_path, capsys):
    out = tmp_path / "out"
    code = main(
        ["run", "force_control", "--robot", "rrp", "--out", str(out), "--no-plot",
         "--set", "duration=0.5"]
    )  # fmt: skip
    assert code == 0
    summary = json.loads((out / "force_control.json").read_text())
    assert summary["robot"] == "rrp" and summary["setup"]["task"]["task_Kp"] > 0
    assert summary["robot_load"]["urdf"].endswith("rrp.urdf")
    assert main(["run", "force_control", "--robot", "link1dof", "--out", str(out)]) == 2
    assert "m = nv = 3" in capsys.readouterr().err
    assert main(["run", "force_control", "--robot", "nosuchrobot", "--out", str(out)]) == 2


@pytest.mark.parametrize(("robot_name", "shrink"), [("ppp", 0.1), ("rrp", 0.95), ("rpr", 0.95)])
def test_adaptive_on_the_robots_own_regressor(robots, robot_name, shrink):
    """The kept columns span the full regressor (fresh samples: Y θ = Y_kept θ_base), and
    Slotine–Li's tracking error shrinks as the estimates adapt: to nothing where the regressor
    is exact (the PPP: C = 0, no damping), below its peak where it is the approximation
    C(q, q̇_r) q̇_r without the joint damping (rotating links)."""
    robot = robots[robot_name]
    result = _run(robots, robot_name, "adaptive_ppp")
    adaptive = result.summary()["setup"]["adaptive"]
    columns, theta_base = adaptive["columns"], np.asarray(adaptive["theta_base"])
    theta = np.concatenate(
        [robot.model.inertias[i].toDynamicParameters() for i in range(1, robot.model.njoints)]
    )
    rng = np.random.default_rng(7)
    data = robot.model.createData()
    for _ in range(10):
        q = rng.uniform(robot.q_lower, robot.q_upper)
        v, a = rng.normal(size=robot.nv), rng.normal(size=robot.nv)
        Y = pin.computeJointTorqueRegressor(robot.model, data, q, v, a)
        np.testing.assert_allclose(Y[:, columns] @ theta_base, Y @ theta, atol=1e-9)
    error = np.abs(result.sim.signals["q_d"] - result.sim.q)
    last = result.sim.t >= result.sim.t[-1] - 2.0
    assert np.all(error[last].max(axis=0) < shrink * error.max(axis=0))


def test_report_for_another_robot(tmp_path):
    """``ppp-pin report --robot R``: sections 1-5 of R, its runs, checks from two derivations
    (sympy, CRBA/RNEA, finite differences) and each run's theory, every one passing."""
    from ppp_pin import report

    outcome = report.build_report(
        tmp_path, progress=False, robot="rpr", animate=False, workers=1,
        names=["joint_pd_no_gravity", "compliance_contact", "force_control"],
        symbolic_budget=None,  # every sympy check compared, however loaded the machine
    )  # fmt: skip
    checks = json.loads(outcome.verification.read_text())["checks"]
    ids = {check["id"] for check in checks}
    assert {"2/B-rnea", "2/B-sympy", "3.2/g-fd", "3.2/g-sympy", "3.1/C-sympy", "4/J_P-fd",
            "5/B_A-sympy", "6/joint_pd_no_gravity", "11/compliance_contact",
            "14/force_control/force", "eom/force_control"} <= ids  # fmt: skip
    assert outcome.ok, [c for c in checks if c["status"] != "pass"]
    page = outcome.index.read_text()
    assert "compliance_contact" in page and "q1" in page
    # the limits in each joint's unit (rpr.urdf: revolute q1, q3, prismatic d2)
    assert "Joint limits: q1 in [-3, 3] rad, d2 in [0, 0.4] m, q3 in [-2.5, 2.5] rad" in page
    # the page is R's: its heading and summary name R, not the PPP's report and its errata
    heading = re.search(r'<h1 id="top">(.*?)</h1>', page).group(1)
    assert heading.startswith("rpr:") and "PPP" not in heading
    summary = re.search(r'<p id="summary">(.*?)</p>', page, re.S).group(1)
    assert f"{len(checks)} checks of rpr" in summary and "errata" not in summary
    assert '<h2>Families not run on this robot</h2>' in page and "UR5 and a Panda" not in page
    # the runs' titles are R's: the PPP's rest position (0.4 m) is not R's plane
    assert "Compliance control in contact on rpr" in page and "rest 0.4 m" not in page
    on_rpr = json.loads((tmp_path / "compliance_contact.json").read_text())
    assert on_rpr["title"] == "Compliance control in contact on rpr"


def test_report_refuses_nothing_silently(tmp_path):
    from ppp_pin import report

    outcome = report.build_report(
        tmp_path, progress=False, robot="link1dof", animate=False, workers=1,
        names=["joint_pd_gravity", "compliance_contact"],
    )  # fmt: skip
    assert outcome.ok
    page = outcome.index.read_text()
    assert "compliance_contact: not run on this robot" in page
    assert not (tmp_path / "compliance_contact.json").exists()


def test_show_lists_the_keys_of_the_set_up_derived_for_a_robot(capsys):
    """``ppp-pin show NAME --robot rrp``: every key of the derived configuration, with the
    derived defaults (the start q_s inside the RRP's joint box) and their units."""
    import dataclasses

    from ppp_pin.cli import main

    assert main(["show", "joint_pd_gravity", "--robot", "rrp"]) == 0
    out = capsys.readouterr().out
    config = experiments.config("joint_pd_gravity", robot="rrp")
    for field in dataclasses.fields(config):
        assert f"\n{field.name} " in out, field.name
    assert '"rrp"' in out
    assert main(["show", "operational_pd_gravity", "--robot", "link1dof"]) == 2  # does not fit
