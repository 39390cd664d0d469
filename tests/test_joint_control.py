"""Joint-space control (report §6-7): the closed loops do what the theory predicts, computed
from the gains recorded in each result and from the dynamics, not from numbers of a run."""

from __future__ import annotations

import numpy as np
import pytest

from ppp_pin import dynamics, experiments, load_robot
from ppp_pin.control.joint import JointInverseDynamics, JointPD
from ppp_pin.control.references import JointReference
from ppp_pin.errors import GainError
from ppp_pin.experiments.joint import scaled_masses
from ppp_pin.state import RobotState


@pytest.fixture(scope="module")
def robot():
    return load_robot()


def _gain(result, name):
    return np.asarray(result.controller[name])


def test_pd_with_gravity_compensation_reaches_set_point(default_run):
    result = default_run("joint_pd_gravity")
    q_d = np.asarray(result.config.q_d)
    np.testing.assert_allclose(result.sim.q[-1], q_d, atol=1e-6)
    np.testing.assert_allclose(result.sim.dq[-1], 0.0, atol=1e-6)
    assert result.controller["gravity_compensation"] is True


def test_pd_without_gravity_compensation_settles_short_by_g_over_kp(robot, default_run):
    result = default_run("joint_pd_no_gravity")
    q_d = np.asarray(result.config.q_d)
    Kp = _gain(result, "Kp")
    g = dynamics.gravity(robot, result.sim.q[-1])
    # steady state: Kp (q_d - q) = g  ->  q = q_d - Kp^-1 g
    expected = q_d - np.linalg.solve(Kp, g)
    np.testing.assert_allclose(result.sim.q[-1], expected, atol=1e-6)
    assert expected[1] == pytest.approx(q_d[1] - 47.8728 / Kp[1, 1], abs=1e-3)
    np.testing.assert_allclose(result.sim.q[-1, [0, 2]], q_d[[0, 2]], atol=1e-6)


def test_pd_sine_steady_response_is_the_linear_frequency_response(robot, default_run):
    result = default_run("joint_pd_sine")
    cfg = result.config
    A, omega = np.asarray(cfg.amplitude), cfg.omega
    Kp, Kd = np.diag(_gain(result, "Kp")), np.diag(_gain(result, "Kd"))
    b = np.diag(dynamics.mass_matrix(robot, np.zeros(3)))
    # with g compensated: b q'' + Kd q' + Kp q = Kp A sin(w t)
    H = Kp / (Kp - b * omega**2 + 1j * Kd * omega)
    t = result.sim.t
    expected = A * np.abs(H) * np.sin(omega * t[:, None] + np.angle(H))
    steady = t > cfg.duration - 2 * np.pi / omega
    np.testing.assert_allclose(result.sim.q[steady], expected[steady], atol=2e-4)
    assert not result.sim.saturated
    assert np.all(np.abs(result.sim.q) < 0.1498)  # the within-limits variant
    assert any("amplitude" in note for note in result.notes)


def test_inverse_dynamics_true_model_tracks(robot, default_run):
    result = default_run("joint_inverse_dynamics")
    error = result.sim.signals["q_d"] - result.sim.q
    travel = np.ptp(result.sim.signals["q_d"], axis=0)
    # continuous time: e = 0 exactly; what is left is the torque's zero-order hold
    assert np.max(np.abs(error)) < 1e-3 * np.max(travel)
    assert not result.sim.saturated
    # the report's set-up takes d2 beyond its upper limit: recorded, not hidden
    (event,) = [e for e in result.sim.limit_events if e.joint == "d2"]
    assert event.side == "upper" and event.limit == pytest.approx(0.1498)
    assert event.worst_value == pytest.approx(0.2, abs=1e-3)
    assert any("d2 went beyond its upper limit" in note for note in result.notes)
    assert result.summary()["limit_events"][0]["joint"] == "d2"


def test_inverse_dynamics_against_end_stops():
    result = experiments.run("joint_inverse_dynamics", joint_limits="stop")
    assert np.max(result.sim.q[:, 1]) <= 0.1498 + 1e-12
    assert result.sim.q[-1, 1] == pytest.approx(0.1498)
    assert result.sim.settings.joint_limits == "stop"


def test_inverse_dynamics_within_limits_variant_records_nothing():
    result = experiments.run("joint_inverse_dynamics", qk2=[0.0, 0.05, 0.1], qk3=[0, -0.05, -0.1])
    assert result.sim.limit_events == ()
    np.testing.assert_allclose(result.sim.q[-1], [0.2, 0.1, -0.1], atol=1e-5)


def test_inverse_dynamics_mismatch_error_on_gravity_loaded_joint(robot, default_run):
    result = default_run("joint_inverse_dynamics_mismatch")
    scale = result.model_mismatch["mass_scale"]
    assert scale != 1.0
    model = scaled_masses(robot, scale)
    q = result.sim.q[-1]
    Kp = _gain(result, "Kp")
    # at rest: B_hat Kp e + g_hat = g  ->  e = (B_hat Kp)^-1 (g - g_hat)
    expected = np.linalg.solve(
        dynamics.mass_matrix(model, q) @ Kp, dynamics.gravity(robot, q) - dynamics.gravity(model, q)
    )
    error = result.sim.signals["q_d"][-1] - q
    np.testing.assert_allclose(error, expected, atol=1e-5)
    assert abs(error[1]) > 0.01
    assert np.all(np.abs(error[[0, 2]]) < 1e-3 * abs(error[1]))
    assert result.summary()["model_mismatch"]["model_masses"][0] == pytest.approx(2.88 * scale)


def test_inverse_dynamics_law_equation(robot):
    rng = np.random.default_rng(3)
    law = JointInverseDynamics(model=robot, Kp=[100, 50, 25], Kd=20)
    q, dq, q_d, dq_d, ddq_d = rng.normal(size=(5, 3)) * 0.1
    y = ddq_d + 20 * (dq_d - dq) + np.diag([100, 50, 25]) @ (q_d - q)
    expected = dynamics.mass_matrix(robot, q) @ y + dynamics.nonlinear_effects(robot, q, dq)
    tau = law.torque(RobotState(robot, q, dq), JointReference(q_d, dq_d, ddq_d))
    np.testing.assert_allclose(tau, expected, atol=1e-10)


def test_gains_recorded_as_full_matrices():
    summary = experiments.run("joint_inverse_dynamics", duration=0.1).summary()
    np.testing.assert_array_equal(summary["controller"]["Kp"], 100 * np.eye(3))
    np.testing.assert_array_equal(summary["controller"]["Kd"], 20 * np.eye(3))
    assert "B(q)" in summary["controller"]["law"]


@pytest.mark.parametrize(
    ("Kp", "match"),
    [
        (-1.0, "positive semi-definite"),
        ([[1, 2, 0], [0, 1, 0], [0, 0, 1]], "symmetric"),
        ([1, 2], "shape"),
    ],
)
def test_bad_gains_raise(robot, Kp, match):
    with pytest.raises(GainError, match=match):
        JointInverseDynamics(model=robot, Kp=Kp, Kd=1.0)
    with pytest.raises(GainError, match=match):
        JointPD(model=robot, Kp=Kp, Kd=1.0)
