"""The parts the laws are built from, each against its closed form written out here: the
references (control/references.py), the trajectories (trajectory.py), the task helpers
(control/task.py) and the gain rules (control/gains.py, analysis.pd_gains / task_pd_gains)."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from ppp_pin import analysis
from ppp_pin.control.gains import gain_matrix
from ppp_pin.control.redundancy import Redundancy
from ppp_pin.control.references import (
    ForceReference,
    JointReference,
    SampledReference,
    TaskReference,
)
from ppp_pin.control.task import (
    check_task_size,
    contact_torque,
    set_up_task_law,
    split_pose_signals,
    task_error,
    task_force,
    task_pose,
    with_redundancy,
)
from ppp_pin.errors import DimensionError, GainError, InvalidArgumentError
from ppp_pin.robots import resolve_robot
from ppp_pin.trajectory import Constant, CubicSpline, Sinusoid

LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


@pytest.fixture(scope="module")
def rrp():
    return resolve_robot("rrp")


# --- references -------------------------------------------------------------------------------


def test_references_fill_zero_rates_and_keep_none():
    joint = JointReference([0.1, 0.2], [1.0, 2.0])
    np.testing.assert_array_equal(joint.ddq, [0.0, 0.0])
    task = TaskReference([1.0, 2.0, 3.0])
    assert not task.dx.any() and not task.ddx.any() and not task.dx.flags.writeable
    force = ForceReference([0.0, 1.0, 0.0], [0.1, 0.2, 0.3])
    assert force.x is None
    np.testing.assert_array_equal(ForceReference([0, 1, 0], [0, 0, 0], [4, 5, 6]).x, [4, 5, 6])
    with pytest.raises(DimensionError, match=r"ForceReference\.x_F"):
        ForceReference([0.0, 1.0, 0.0], [0.1, 0.2])
    with pytest.raises(ValueError, match=r"JointReference\.q"):
        JointReference([0.0, np.nan])


def test_sampled_reference_table_is_the_trajectory_at_the_sample_times():
    wave = Sinusoid(amplitude=(0.1, 0.2), omega=3.0)
    times = np.linspace(0.0, 2.0, 9)
    sampled = SampledReference(wave, JointReference, times, 2)
    for k, t in enumerate(times):
        amplitude = np.array([0.1, 0.2])
        p, v, a = (amplitude * np.sin(3 * t), 3 * amplitude * np.cos(3 * t),
                   -9 * amplitude * np.sin(3 * t))
        for column, expected in zip(sampled.table, (p, v, a)):
            np.testing.assert_allclose(column[k], expected, atol=1e-15)
        np.testing.assert_allclose(sampled.at(float(t)).dq, v, atol=1e-15)


# --- trajectories -----------------------------------------------------------------------------


def test_two_point_spline_is_the_rest_to_rest_cubic():
    """q(t) = q0 + Δ (3 s² − 2 s³), s = t/T, with zero end velocities (Siciliano eq. 4.5)."""
    q0, q1, T = np.array([0.1, -0.2]), np.array([0.5, 0.3]), 2.0
    spline = CubicSpline(times=(0.0, T), waypoints=(tuple(q0), tuple(q1)))
    delta = q1 - q0
    for t in (0.0, 0.3, 1.0, 1.7, 2.0):
        s = t / T
        p, v, a = spline(t)
        np.testing.assert_allclose(p, q0 + delta * (3 * s**2 - 2 * s**3), atol=1e-15)
        np.testing.assert_allclose(v, delta * (6 * s - 6 * s**2) / T, atol=1e-15)
        if 0.0 < t < T:  # at rest outside (t0, tK): zero acceleration there
            np.testing.assert_allclose(a, delta * (6 - 12 * s) / T**2, atol=1e-14)
    np.testing.assert_array_equal(spline(-1.0)[0], q0)
    np.testing.assert_array_equal(spline(5.0)[0], q1)


def test_continuous_spline_velocities_solve_the_tridiagonal_system():
    """For three waypoints the one interior velocity is
    v1 = 3 (T0² (q2 − q1) + T1² (q1 − q0)) / (T0 T1 2 (T0 + T1))   (Siciliano eq. 4.22)."""
    times, points = (0.0, 1.0, 3.0), (0.0, 1.0, 0.5)
    spline = CubicSpline.per_axis(times, points)
    T0, T1 = 1.0, 2.0
    v1 = 3 * (T0**2 * (0.5 - 1.0) + T1**2 * (1.0 - 0.0)) / (T0 * T1 * 2 * (T0 + T1))
    assert spline(1.0)[1][0] == pytest.approx(v1, abs=1e-14)


@pytest.mark.parametrize(
    "trajectory",
    [
        CubicSpline.per_axis((0.0, 0.5, 2.0), (0.0, 0.3, -0.1), (1.0, 1.2, 0.9)),
        Sinusoid(amplitude=(0.1, 0.3), omega=(2.0, 5.0), offset=0.2, phase=(0.0, 1.0)),
        Constant((0.4, -0.4)),
    ],
)
def test_sample_is_the_trajectory_at_each_time(trajectory):
    times = np.linspace(-0.5, 2.5, 31)
    table = trajectory.sample(times)
    for k, t in enumerate(times):
        for column, value in zip(table, trajectory(float(t))):
            np.testing.assert_allclose(column[k], value, atol=1e-15)


def test_sinusoid_formula_with_phase():
    wave = Sinusoid(amplitude=(0.2,), omega=4.0, offset=(1.0,), phase=0.5)
    t = 0.7
    p, v, a = wave(t)
    assert p[0] == pytest.approx(1.0 + 0.2 * np.sin(4 * t + 0.5))
    assert v[0] == pytest.approx(0.8 * np.cos(4 * t + 0.5))
    assert a[0] == pytest.approx(-3.2 * np.sin(4 * t + 0.5))
    with pytest.raises(ValueError, match="omega must be finite"):
        Sinusoid(amplitude=(0.1,), omega=np.inf)


# --- task helpers -----------------------------------------------------------------------------


def test_task_pose_error_force_and_contact_torque(rrp):
    q = np.array([0.2, 0.5, 0.3])
    pin.framesForwardKinematics(rrp.model, rrp.data, q)
    placement = rrp.data.oMf[rrp.ee_frame_id]
    np.testing.assert_allclose(task_pose(rrp, q), placement.translation, atol=1e-15)
    error = task_error([0.0, 0.0, 3.0, 0.0, 0.0, -3.0], np.zeros(6), "pose")
    np.testing.assert_allclose(error, [0, 0, 3.0, 0, 0, -3.0])  # |angle| < π: kept
    wrapped = task_error(np.zeros(6), [0, 0, 0, 3.5, 0, 0], "pose")[3]
    assert wrapped == pytest.approx(2 * np.pi - 3.5)
    np.testing.assert_array_equal(task_force([1.0, 2.0, 3.0], "pose"), [1, 2, 3, 0, 0, 0])
    h_e = np.array([0.0, 5.0, -2.0])
    J_P = np.array(pin.computeFrameJacobian(rrp.model, rrp.data, q, rrp.ee_frame_id, LWA))[:3]
    np.testing.assert_allclose(contact_torque(rrp, q, h_e), J_P.T @ h_e, atol=1e-12)


def test_split_pose_signals_puts_the_angles_apart():
    signals = {"x_d": np.arange(12.0).reshape(2, 6), "x_F": np.zeros((2, 6)),
               "f_d": np.ones((2, 6))}
    out = split_pose_signals("pose", signals)
    np.testing.assert_array_equal(out["x_d"], [[0, 1, 2], [6, 7, 8]])
    np.testing.assert_array_equal(out["phi_d"], [[3, 4, 5], [9, 10, 11]])
    assert out["x_F"].shape == (2, 6) and out["mu_d"].shape == (2, 3)
    assert split_pose_signals("position", signals) is signals


def test_task_size_and_law_set_up(rrp):
    with pytest.raises(DimensionError, match="m = 6, 'rrp' has nv = 3"):
        check_task_size(rrp, "pose", "MyLaw", None)
    with pytest.raises(DimensionError, match="m = 6 > nv = 3"):
        check_task_size(rrp, "pose", "MyLaw", Redundancy())

    class Law:
        model, task, redundancy, Md, Kp = rrp, "position", None, [1.0, 2.0, 4.0], 5.0

    law = Law()
    set_up_task_law(law, "Kp", mass="Md")
    np.testing.assert_allclose(law.Md_inv, np.diag([1.0, 0.5, 0.25]))
    np.testing.assert_array_equal(law.Kp, 5.0 * np.eye(3))
    text = with_redundancy({"law": "y = J_A^-1 a"}, Redundancy(q_posture=np.zeros(3), K_null=1.0))
    assert text["law"] == "y = J_A# a + (I - J_A^T J_A#^T) tau_0" and "K_null" in text


# --- gain rules -------------------------------------------------------------------------------


def test_gain_matrix_forms_and_refusals():
    np.testing.assert_array_equal(gain_matrix("Kp", 3.0, 2), [[3.0, 0.0], [0.0, 3.0]])
    np.testing.assert_array_equal(gain_matrix("Kp", [1.0, 2.0], 2), np.diag([1.0, 2.0]))
    full = gain_matrix("Kp", [[2.0, 1.0], [1.0, 2.0]], 2)
    assert not full.flags.writeable
    for value, match in (
        ([1.0, 2.0, 3.0], "2-vector or a 2x2 matrix"),
        ([[1.0, 2.0], [0.0, 1.0]], "symmetric"),
        ([1.0, -1.0], "positive semi-definite"),
        ([[1.0, 2.0], [2.0, 1.0]], "positive semi-definite"),
        ("a", "numeric"),
        ([1.0, np.inf], "finite"),
    ):
        with pytest.raises(GainError, match=match):
            gain_matrix("Kp", value, 2)
    with pytest.raises(GainError, match="positive definite"):
        gain_matrix("Md", [1.0, 0.0], 2, positive=True)


def test_pd_gains_are_the_inertia_times_the_spec(rrp):
    """K_p = B ω², K_d = 2 ζ ω B (B or its diagonal); the task rule with B_A = (J B⁻¹ Jᵀ)⁻¹."""
    q = np.array([0.2, 0.5, 0.3])
    M = pin.crba(rrp.model, rrp.data, q)
    M = np.triu(M) + np.triu(M, 1).T
    full = analysis.pd_gains(rrp, q, zeta=0.6, omega_n=9.0, diagonal=False)
    np.testing.assert_allclose(full.Kp, 81.0 * M)
    np.testing.assert_allclose(full.Kd, 2 * 0.6 * 9.0 * M)
    diagonal = analysis.pd_gains(rrp, q, zeta=0.6, omega_n=9.0)
    np.testing.assert_allclose(diagonal.Kp, 81.0 * np.diag(np.diag(M)))
    J_P = np.array(pin.computeFrameJacobian(rrp.model, rrp.data, q, rrp.ee_frame_id, LWA))[:3]
    B_A = np.linalg.inv(J_P @ np.linalg.inv(M) @ J_P.T)
    task = analysis.task_pd_gains(rrp, q, zeta=1.0, omega_n=5.0, diagonal=False)
    np.testing.assert_allclose(task.Kp, 25.0 * B_A, rtol=1e-10)
    np.testing.assert_allclose(task.Kd, 10.0 * B_A, rtol=1e-10)
    for zeta, omega in ((-0.1, 5.0), (0.5, 0.0), (True, 5.0), (0.5, np.nan)):
        with pytest.raises(InvalidArgumentError):
            analysis.pd_gains(rrp, q, zeta=zeta, omega_n=omega)
