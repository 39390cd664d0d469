"""The control errata E16-E20 of docs/errata.md: each corrected equation against its reference.

References are built here from the report's corrected equations: the plant's B, g, n from
Pinocchio (dynamics), the Jacobian by finite differences of the forward kinematics, the
closed loop by the forward dynamics. Anisotropic gains make the printed variants differ.
"""

from __future__ import annotations

import numpy as np
import pytest

import ppp_pin
from ppp_pin import dynamics, experiments, kinematics
from ppp_pin.control.interaction import Compliance, Impedance
from ppp_pin.control.operational import OperationalInverseDynamics
from ppp_pin.control.references import TaskReference
from ppp_pin.state import RobotState

KD = np.diag([10.0, 20.0, 30.0])
KP = np.diag([300.0, 400.0, 500.0])


@pytest.fixture(scope="module")
def ppp() -> ppp_pin.Robot:
    return ppp_pin.load_robot()


def fd_jacobian(robot, q, h=1e-6):
    """∂p_E/∂q by central differences of the forward kinematics."""
    columns = []
    for i in range(robot.nv):
        step = np.zeros(robot.nv)
        step[i] = h
        plus = kinematics.forward(robot, q + step)[:3, 3]
        minus = kinematics.forward(robot, q - step)[:3, 3]
        columns.append((plus - minus) / (2 * h))
    return np.column_stack(columns)


def random_state(rng):
    q = rng.uniform(-0.1, 0.1, 3)
    dq = rng.normal(scale=0.3, size=3)
    return q, dq


def test_e16_operational_inverse_dynamics_damps_the_error_rate(ppp):
    rng = np.random.default_rng(16)
    law = OperationalInverseDynamics(model=ppp, Kp=KP, Kd=KD)
    for _ in range(5):
        q, dq = random_state(rng)
        x_d, dx_d, ddx_d = rng.normal(scale=0.1, size=(3, 3))
        J = fd_jacobian(ppp, q)
        x_e = kinematics.forward(ppp, q)[:3, 3]
        a = ddx_d + KD @ (dx_d - J @ dq) + KP @ (x_d - x_e)  # J̇ = 0 for the PPP
        B, n = dynamics.mass_matrix(ppp, q), dynamics.nonlinear_effects(ppp, q, dq)
        expected = B @ np.linalg.solve(J, a) + n
        tau = law.torque(RobotState(ppp, q, dq), TaskReference(x_d, dx_d, ddx_d))
        np.testing.assert_allclose(tau, expected, atol=1e-6)
        printed = B @ np.linalg.solve(J, ddx_d + KD @ dx_d + KP @ (x_d - x_e)) + n
        assert not np.allclose(tau, printed, atol=1e-3)


def test_e17_compliance_damping_acts_on_the_task_velocity(ppp):
    rng = np.random.default_rng(17)
    law = Compliance(model=ppp, Kp=KP, Kd=KD)
    for _ in range(5):
        q, dq = random_state(rng)
        x_d = rng.uniform(0.15, 0.35, 3)
        J = fd_jacobian(ppp, q)
        x_tilde = x_d - kinematics.forward(ppp, q)[:3, 3]
        g = dynamics.gravity(ppp, q)
        expected = g + J.T @ (KP @ x_tilde - KD @ J @ dq)
        tau = law.torque(RobotState(ppp, q, dq), TaskReference(x_d))
        np.testing.assert_allclose(tau, expected, atol=1e-6)
        printed = g + J.T @ (KP @ x_tilde - KD @ dq)  # K_D(q, x̃) q̇ read as K_D q̇
        assert not np.allclose(tau, printed, atol=1e-3)


def test_e18_impedance_closed_loop_is_the_impedance(ppp):
    """τ into B q̈ + n = τ − Jᵀ h_e: the task error obeys M_d x̃̈ + K_D x̃̇ + K_P x̃ = h_A."""
    rng = np.random.default_rng(18)
    Md = np.diag([1.0, 2.0, 3.0])
    law = Impedance(model=ppp, Md=Md, Kd=KD, Kp=KP)
    for _ in range(5):
        q, dq = random_state(rng)
        x_d, dx_d, ddx_d = rng.normal(scale=0.1, size=(3, 3))
        h_e = rng.normal(scale=5.0, size=3)
        J = fd_jacobian(ppp, q)
        tau = law.torque(RobotState(ppp, q, dq, h_e), TaskReference(x_d, dx_d, ddx_d))
        ddq = dynamics.forward_dynamics(ppp, q, dq, tau - J.T @ h_e)
        ddx = J @ ddq  # J̇ = 0 for the PPP
        x_tilde = x_d - kinematics.forward(ppp, q)[:3, 3]
        lhs = Md @ (ddx_d - ddx) + KD @ (dx_d - J @ dq) + KP @ x_tilde
        np.testing.assert_allclose(lhs, h_e, atol=1e-6)


def test_e19_admittance_inner_loop_tracks_the_compliant_frame(default_run):
    sim = default_run("admittance_contact").sim
    x_e, x_t, x_d = sim.x[-1], sim.signals["x_t"][-1], sim.signals["x_d"][-1]
    assert sim.h_e[-1, 1] > 1.0  # at rest in contact
    np.testing.assert_allclose(x_e, x_t, atol=1e-5)
    # the printed K_P (x_d − x_e) would hold x_e at x_d: it is millimetres away
    assert abs(x_d[1] - x_e[1]) > 5e-3


def test_e20_parallel_position_set_point_is_x_and_z():
    result = experiments.run("parallel_force_position")
    x_d = np.asarray(result.config.x_d)
    assert (x_d[0], x_d[2]) == (0.3, 0.1)
    np.testing.assert_allclose(result.sim.x[-1, [0, 2]], [0.3, 0.1], atol=1e-5)
    assert result.sim.h_e[-1, 1] > 0.5  # y is the force-controlled axis, in contact
