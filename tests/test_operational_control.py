"""Operational-space control (report §9-10): laws against independent references, runs vs theory.

References: finite differences of the forward kinematics (never J_A itself), the forward
dynamics, and closed-form equilibria computed from the gains recorded in each result's JSON.
"""

from __future__ import annotations

import numpy as np
import pytest

import ppp_pin
from ppp_pin import dynamics, experiments, kinematics
from ppp_pin.control.operational import (
    OperationalInverseDynamics,
    OperationalPD,
    TaskTracking,
    resolved_acceleration_torque,
    task_error,
    task_force,
    task_pose,
)
from ppp_pin.control.references import TaskReference
from ppp_pin.errors import DimensionError, GainError
from ppp_pin.robot import example_robot_data_dir
from ppp_pin.sim import simulate
from ppp_pin.state import RobotState
from ppp_pin.trajectory import Constant

UR5_URDF = "example-robot-data/robots/ur_description/urdf/ur5_robot.urdf"
UR5_Q0 = np.array([0.3, -1.2, 1.4, -1.6, -1.4, 0.4])  # away from wrist and ZYZ singularities


@pytest.fixture(scope="module")
def ppp() -> ppp_pin.Robot:
    return ppp_pin.load_robot()


@pytest.fixture(scope="module")
def ur5() -> ppp_pin.Robot:
    return ppp_pin.load_robot(example_robot_data_dir() / UR5_URDF, ee_frame="tool0")


@pytest.fixture(scope="module")
def runs(default_run) -> dict[str, experiments.ExperimentResult]:
    names = ("operational_pd_gravity", "operational_pd_no_gravity", "operational_inverse_dynamics")
    return {name: default_run(name) for name in names}


def fd_jacobian(robot, q, task, h=1e-6):
    """∂x/∂q of task_pose by central differences (angles wrapped)."""
    columns = []
    for i in range(robot.nv):
        step = np.zeros(robot.nv)
        step[i] = h
        plus, minus = task_pose(robot, q + step, task), task_pose(robot, q - step, task)
        columns.append(-task_error(minus, plus, task) / (2 * h))
    return np.column_stack(columns)


# --- task helpers -------------------------------------------------------------------------


def test_task_error_wraps_angles_into_minus_pi_pi():
    x_d = np.array([0.1, 0.2, 0.3, np.pi - 0.1, 0.5, -np.pi + 0.05])
    x = np.array([0.0, 0.0, 0.0, -np.pi + 0.1, 0.4, np.pi - 0.05])
    error = task_error(x_d, x, "pose")
    np.testing.assert_allclose(error, [0.1, 0.2, 0.3, -0.2, 0.1, 0.1], atol=1e-12)


def test_task_force_pads_the_pose_task_with_zero_moment():
    np.testing.assert_array_equal(task_force([1.0, 2.0, 3.0], "pose"), [1, 2, 3, 0, 0, 0])
    np.testing.assert_array_equal(task_force([1.0, 2.0, 3.0]), [1, 2, 3])
    with pytest.raises(ValueError, match="task must be one of"):
        task_force([1.0, 2.0, 3.0], "orientation")


def test_laws_validate_their_gains_and_task_dimension(ppp):
    with pytest.raises(GainError, match="Kp"):
        OperationalPD(model=ppp, Kp=[100.0, -1.0, 100.0], Kd=10.0)
    with pytest.raises(DimensionError, match=r"m = 6.*nv = 3"):
        OperationalInverseDynamics(model=ppp, Kp=1.0, Kd=1.0, task="pose")


# --- the laws against independent references ----------------------------------------------


@pytest.mark.parametrize(("robot_name", "task"), [("ppp", "position"), ("ur5", "pose")])
def test_operational_pd_torque_matches_the_formula_with_fd_jacobian(robot_name, task, ppp, ur5):
    robot = ppp if robot_name == "ppp" else ur5
    rng = np.random.default_rng(9)
    q = np.zeros(3) + rng.uniform(-0.1, 0.1, 3) if robot_name == "ppp" else UR5_Q0
    dq = rng.normal(size=robot.nv)
    m = 3 if task == "position" else 6
    x_d = task_pose(robot, q, task) + rng.normal(scale=0.05, size=m)
    Kp, Kd = np.diag(rng.uniform(100, 500, m)), np.diag(rng.uniform(10, 50, m))
    law = OperationalPD(model=robot, Kp=Kp, Kd=Kd, task=task)
    J_A = fd_jacobian(robot, q, task)
    error = task_error(x_d, task_pose(robot, q, task), task)
    expected = dynamics.gravity(robot, q) + J_A.T @ (Kp @ error - Kd @ J_A @ dq)
    tau = law.torque(RobotState(robot, q, dq), TaskReference(x_d))
    np.testing.assert_allclose(tau, expected, rtol=1e-6, atol=1e-6)


@pytest.mark.parametrize(("robot_name", "task"), [("ppp", "position"), ("ur5", "pose")])
def test_resolved_acceleration_torque_produces_the_asked_task_acceleration(
    robot_name, task, ppp, ur5
):
    """Apply τ to the forward dynamics; ẍ from second differences of x(q(t)) equals a."""
    robot = ppp if robot_name == "ppp" else ur5
    rng = np.random.default_rng(4)
    q = rng.uniform(-0.1, 0.1, 3) if robot_name == "ppp" else UR5_Q0
    dq = rng.normal(scale=0.3, size=robot.nv)
    a = rng.normal(size=3 if task == "position" else 6)
    h_e = rng.normal(size=3)
    state = RobotState(robot, q, dq, h_e)
    tau = resolved_acceleration_torque(state, a, task, contact=True)
    J_P = kinematics.geometric_jacobian(robot, q)[:3]
    ddq = dynamics.forward_dynamics(robot, q, dq, tau - J_P.T @ h_e)
    h = 1e-4

    def x(t):
        return task_pose(robot, q + dq * t + 0.5 * ddq * t * t, task)

    ddx = (task_error(x(h), x(0.0), task) - task_error(x(0.0), x(-h), task)) / h**2
    np.testing.assert_allclose(ddx, a, atol=2e-5)


def test_pose_task_inverse_dynamics_regulates_a_6dof_arm(ur5):
    """The same code on a 6-DoF arm with the ZYZ pose task: x_e → x_d, position and angles."""
    target = UR5_Q0 + np.array([0.1, -0.1, 0.1, 0.1, -0.1, 0.1])
    x_d = task_pose(ur5, target, "pose")
    law = OperationalInverseDynamics(model=ur5, Kp=100.0, Kd=20.0, task="pose")
    controller = TaskTracking(law=law, reference=Constant(x_d))
    sim = simulate(ur5, controller, UR5_Q0, duration=1.5, torque_limit=np.inf)
    final_error = task_error(x_d, task_pose(ur5, sim.q[-1], "pose"), "pose")
    # ω_n = 10 rad/s, critically damped: e(t) ≤ e0 (1 + ω t) e^{-ω t} ≈ 2.4e-6 e0 at 1.5 s
    initial_error = np.abs(task_error(x_d, task_pose(ur5, UR5_Q0, "pose"), "pose")).max()
    assert np.abs(final_error).max() < 1e-5 * initial_error
    np.testing.assert_allclose(sim.q[-1], target, atol=1e-5)


# --- the experiments against theory -------------------------------------------------------


def test_operational_pd_reaches_the_set_point(runs):
    result = runs["operational_pd_gravity"]
    np.testing.assert_allclose(result.sim.x[-1], result.config.x_d, atol=1e-5)
    assert result.sim.limit_events == ()


def test_without_gravity_compensation_z_settles_short_by_g_A_over_Kp(runs, ppp):
    result = runs["operational_pd_no_gravity"]
    summary = result.summary()
    Kp = np.array(summary["controller"]["Kp"])
    g_A = dynamics.operational_space(ppp, result.sim.q[-1], np.zeros(3)).g_A
    expected = np.asarray(result.config.x_d) - np.linalg.solve(Kp, g_A)
    np.testing.assert_allclose(result.sim.x[-1], expected, atol=1e-5)
    assert expected[2] < result.config.x_d[2] - 0.1  # the offset is not negligible


def test_operational_pd_saturates_d2_at_the_start_and_says_so(runs, ppp):
    result = runs["operational_pd_gravity"]
    summary = result.summary()
    Kp = np.array(summary["controller"]["Kp"])
    x_0 = np.asarray(result.config.x_0)
    J_A = fd_jacobian(ppp, result.sim.q[0], "position")
    asked = dynamics.gravity(ppp, result.sim.q[0]) + J_A.T @ Kp @ (result.config.x_d - x_0)
    np.testing.assert_allclose(result.sim.tau_command[0], asked, atol=1e-6)
    assert asked[1] > 50.0
    np.testing.assert_allclose(result.sim.tau[0], np.clip(asked, -50.0, 50.0), atol=1e-12)
    assert np.abs(result.sim.tau).max() <= 50.0
    assert summary["saturated"] is True
    assert any("saturation" in note and "d2" in note for note in summary["notes"])


def test_operational_inverse_dynamics_tracks_the_splines(runs):
    result = runs["operational_inverse_dynamics"]
    sim = result.sim
    error = sim.signals["x_d"] - sim.x
    # sampling alone: 0.1 mm is 0.1 % of the 0.1-0.15 m motion of each axis
    assert np.abs(error).max() < 1e-4
    for axis, key in enumerate(("x_waypoints", "y_waypoints", "z_waypoints")):
        np.testing.assert_allclose(sim.x[-1, axis], getattr(result.config, key)[-1], atol=1e-6)
    assert not sim.saturated
    assert sim.limit_events == ()


def test_inverse_dynamics_error_is_due_to_sampling(runs):
    """Halving the controller's step at least halves the tracking error (it vanishes with dt)."""
    coarse = runs["operational_inverse_dynamics"].sim
    fine = experiments.run("operational_inverse_dynamics", dt=5e-4, duration=1.5).sim
    window = coarse.t <= 1.5
    coarse_error = np.abs(coarse.signals["x_d"] - coarse.x)[window].max()
    fine_error = np.abs(fine.signals["x_d"] - fine.x).max()
    assert fine_error < 0.6 * coarse_error


def test_results_record_gains_and_references(runs, tmp_path):
    result = runs["operational_inverse_dynamics"]
    summary = result.summary()
    assert summary["controller"]["Kp"] == (400.0 * np.eye(3)).tolist()
    assert summary["environment"] is None
    paths = result.save(tmp_path, plot=False)
    with np.load(paths["npz"]) as arrays:
        for key in ("x_d", "dx_d", "ddx_d", "x", "tau", "h_e"):
            assert arrays[key].shape == (len(result.sim.t), 3)
