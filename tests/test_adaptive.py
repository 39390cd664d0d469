"""Adaptive control (report §8): regressors against the equations of motion, tracking error
to zero, and parameter convergence where the reference excites the regressor."""

from __future__ import annotations

import json

import numpy as np
import pinocchio as pin
import pytest

from ppp_pin import experiments, load_robot
from ppp_pin.control.adaptive import AdaptiveTracking, LinkRegressor, PinocchioRegressor, SlotineLi
from ppp_pin.errors import DimensionError, GainError
from ppp_pin.experiments.adaptive import excitation
from ppp_pin.robot import urdf_path
from ppp_pin.state import RobotState
from ppp_pin.trajectory import Sinusoid


@pytest.fixture(scope="module")
def link():
    return load_robot(urdf_path("link1dof"))


@pytest.fixture(scope="module")
def ppp():
    return load_robot()


@pytest.fixture(scope="module")
def report_run(default_run):
    return default_run("adaptive_1dof")


def _plant_torque(robot, q, dq, ddq):
    return pin.rnea(robot.model, robot.data, q, dq, ddq) + robot.model.damping * dq


def test_link_regressor_is_the_plant(link):
    theta = LinkRegressor.true_parameters(link)
    # the URDF's numbers: I = m/12 (L^2 + a^2) + m l_c^2, F = damping, G = m g l_c
    np.testing.assert_allclose(theta, [2 / 12 * (0.36 + 0.0016) + 2 * 0.09, 0.5, 2 * 9.81 * 0.3])
    rng = np.random.default_rng(11)
    for q, dq, ddq in rng.normal(size=(5, 3, 1)):
        Y = LinkRegressor()(q, dq, dq, ddq)
        np.testing.assert_allclose(Y @ theta, _plant_torque(link, q, dq, ddq), atol=1e-12)
        # the report's pairing theta = [F, I, G] against the same Y is not the plant
        assert not np.allclose(Y @ theta[[1, 0, 2]], _plant_torque(link, q, dq, ddq))


def test_pinocchio_regressor_for_the_ppp(ppp):
    rng = np.random.default_rng(5)
    full = PinocchioRegressor(robot=ppp, columns=tuple(range(30)))
    masses = PinocchioRegressor(robot=ppp, columns=(0, 10, 20))
    np.testing.assert_allclose(masses.true_parameters(ppp), [2.88, 2.88, 2.0])
    for q, dq, ddq in rng.normal(size=(5, 3, 3)) * 0.1:
        Y = full(q, dq, dq, ddq)
        np.testing.assert_allclose(
            Y @ full.all_parameters(ppp), _plant_torque(ppp, q, dq, ddq), atol=1e-10
        )
        others = np.delete(Y, [0, 10, 20], axis=1)
        np.testing.assert_allclose(others, 0.0, atol=1e-12)  # only the masses matter
        np.testing.assert_allclose(
            masses(q, dq, dq, ddq) @ [2.88, 2.88, 2.0], _plant_torque(ppp, q, dq, ddq), atol=1e-10
        )


def test_tracking_error_tends_to_zero(report_run):
    error = report_run.sim.signals["q_d"][:, 0] - report_run.sim.q[:, 0]
    t = report_run.sim.t
    early, late = np.abs(error[t < 1.0]).max(), np.abs(error[t > t[-1] - 2.0]).max()
    assert late < 1e-3 and late < early / 20
    assert not report_run.sim.saturated


def test_excited_parameters_converge_under_the_report_sinusoid(report_run):
    # A single zero-mean sinusoid leaves one direction of theta almost unexcited (ddq_r and
    # sin q nearly collinear). What the theory promises: F and the excited combination
    # converge; the leftover error lies along the least-excited direction.
    sim, theta = report_run.sim, report_run.arrays["theta"]
    theta_err = sim.signals["theta_hat"][-1] - theta
    assert abs(theta_err[1] / theta[1]) < 0.01  # F
    law = SlotineLi(
        regressor=LinkRegressor(),
        Lambda=report_run.controller["Lambda"],
        KD=report_run.controller["KD"],
        Gamma=report_run.controller["Gamma"],
    )
    rows = [
        LinkRegressor()(q, dq, dq_d, ddq_d)
        for q, dq, dq_d, ddq_d in zip(sim.q, sim.dq, sim.signals["dq_d"], sim.signals["ddq_d"])
    ]
    Y = np.concatenate(rows)
    # prediction error of the estimated model along the motion: small against Y theta
    assert np.sqrt(np.mean((Y @ theta_err) ** 2)) < 0.02 * np.sqrt(np.mean((Y @ theta) ** 2))
    M = Y.T @ Y / len(Y)
    eigenvalues, vectors = np.linalg.eigh(M)
    assert eigenvalues[0] < 1e-2 * eigenvalues[1]
    alignment = abs(vectors[:, 0] @ theta_err) / np.linalg.norm(theta_err)
    assert alignment > 0.9
    assert excitation(law, sim)[0] < 0.01


def test_estimates_converge_with_a_persistently_exciting_sinusoid():
    result = experiments.run("adaptive_1dof", offset=0.5)  # q_d = 0.5 + sin(2 t)
    theta = result.arrays["theta"]
    theta_hat = result.sim.signals["theta_hat"]
    start_error = np.abs(theta_hat[0] - theta) / theta
    np.testing.assert_allclose(start_error, 0.2)  # 80 % of the truth
    assert np.all(np.abs(theta_hat[-1] - theta) / theta < 0.02)
    assert result.metrics["excitation_eigenvalues"][0] > 0.1


def test_adaptive_result_arrays_and_notes(report_run):
    arrays = report_run.npz_arrays()
    assert arrays["theta"].shape == (3,)
    assert arrays["theta_hat"].shape == (len(arrays["t"]), 3)
    summary = report_run.summary()
    assert summary["controller"]["parameters"] == ["I", "F", "G"]
    np.testing.assert_array_equal(summary["controller"]["Gamma"], np.diag([2.0, 7.5, 35.0]))
    notes = " ".join(summary["notes"])
    assert "80%" in notes and "contradicts" in notes


def test_adaptive_ppp_tracks_and_identifies_the_excited_masses(default_run):
    result = default_run("adaptive_ppp")
    sim, theta = result.sim, result.arrays["theta"]
    error = sim.signals["q_d"] - sim.q
    assert np.abs(error[sim.t > sim.t[-1] - 2.0]).max() < 5e-3
    theta_hat = sim.signals["theta_hat"][-1]
    assert theta_hat[0] == pytest.approx(theta[0], rel=0.03)  # m1
    assert theta_hat[1] + theta_hat[2] == pytest.approx(theta[1] + theta[2], rel=0.01)  # m2 + m3
    assert not sim.saturated


def test_update_law_integrates_gamma_y_sigma(link):
    law = SlotineLi(regressor=LinkRegressor(), Lambda=5.0, KD=10.0, Gamma=[2.0, 7.5, 35.0])
    controller = AdaptiveTracking(
        law=law, reference=Sinusoid(amplitude=(1.0,), omega=2.0), theta0=[0.2, 0.4, 5.0]
    )
    q, dq = np.array([0.1]), np.array([-0.3])
    state = RobotState(link, q, dq)
    controller.reset(np.array([0.0, 0.01]))
    controller.command(0.0, state)
    controller.command(0.01, state)
    first, second = controller.signals()["theta_hat"]
    q_d, dq_d, ddq_d = Sinusoid(amplitude=(1.0,), omega=2.0)(0.0)
    dq_r, ddq_r = dq_d + 5 * (q_d - q), ddq_d + 5 * (dq_d - dq)
    sigma = dq_r - dq
    Y = np.array([[ddq_r[0], dq_r[0], np.sin(q[0])]])
    np.testing.assert_allclose(first, [0.2, 0.4, 5.0])
    np.testing.assert_allclose(second - first, 0.01 * np.diag([2.0, 7.5, 35.0]) @ Y.T @ sigma)
    controller.reset(np.array([0.0]))
    controller.command(0.0, state)
    np.testing.assert_allclose(controller.signals()["theta_hat"], [[0.2, 0.4, 5.0]])


def test_bad_adaptive_input():
    with pytest.raises(GainError, match="Lambda must be positive definite"):
        SlotineLi(regressor=LinkRegressor(), Lambda=0.0, KD=1.0, Gamma=1.0)
    with pytest.raises(GainError, match="Gamma"):
        SlotineLi(regressor=LinkRegressor(), Lambda=1.0, KD=1.0, Gamma=[1.0, -1.0, 1.0])
    law = SlotineLi(regressor=LinkRegressor(), Lambda=1.0, KD=1.0, Gamma=1.0)
    with pytest.raises(DimensionError, match="theta0"):
        AdaptiveTracking(law=law, reference=Sinusoid(amplitude=(1.0,)), theta0=[1.0, 2.0])


# --- the derived adaptive family on a 1-joint robot (issue 14) --------------------------------


def test_pinocchio_regressor_keeps_its_row_on_a_1dof_robot(link):
    """eigenpy returns (10,) for a 1-DoF model's regressor; the law's Y is (1, p), and
    Y θ = RNEA (no damping in either) = I q̈ + G sin q with the link's I and G."""
    full = PinocchioRegressor(robot=link, columns=tuple(range(10)))
    theta = full.all_parameters(link)
    inertia, _, G = LinkRegressor.true_parameters(link)
    rng = np.random.default_rng(3)
    for q, dq, ddq in rng.normal(size=(5, 3, 1)):
        Y = full(q, dq, dq, ddq)
        assert Y.shape == (1, 10)
        np.testing.assert_allclose(Y @ theta, pin.rnea(link.model, link.data, q, dq, ddq))
        np.testing.assert_allclose(Y @ theta, inertia * ddq + G * np.sin(q), atol=1e-12)
    assert PinocchioRegressor(robot=link, columns=(3,))(q, dq, dq, ddq).shape == (1, 1)


def _lyapunov(result, robot):
    """V = ½ σᵀ B(q) σ + ½ θ̃ᵀ Γ⁻¹ θ̃ along a logged run, θ̃ = θ̂ − θ, with the gains the result
    records (its controller), B from CRBA here; and the run's q̇_r = q̇_d + Λ (q_d − q)."""
    sim, gains = result.sim, result.controller
    Gamma, Lambda = np.asarray(gains["Gamma"]), np.asarray(gains["Lambda"])
    sigma, error = sim.signals["sigma"], sim.signals["theta_hat"] - result.arrays["theta"]
    data = robot.model.createData()
    B = np.array([pin.crba(robot.model, data, q) for q in sim.q])
    V = 0.5 * np.einsum("ni,nij,nj->n", sigma, B, sigma)
    V += 0.5 * np.einsum("ni,ij,nj->n", error, np.linalg.inv(Gamma), error)
    dq_r = sim.signals["dq_d"] + (sim.signals["q_d"] - sim.q) @ Lambda.T
    return V, sigma, dq_r


def _damping_free(robot):
    import dataclasses

    model = pin.Model(robot.model)
    model.damping[:] = 0.0
    return dataclasses.replace(robot, model=model, data=model.createData())


def test_derived_adaptive_on_a_1joint_robot_follows_slotine_li(link):
    """The derived adaptive family on the link without its damping, where Pinocchio's
    regressor is the whole plant (one joint: C = 0): V̇ = −σᵀ K_D σ ≤ 0, so V never rises
    (beyond the per-step integration error, far below the per-step fall) and
    ∫ σᵀ K_D σ dt = V(0) − V(T); the tracking error shrinks, well below a run whose estimates
    are frozen at θ̂(0) (Γ = 0)."""
    robot = _damping_free(link)
    result = experiments.run("adaptive_ppp", robot=robot)
    assert result.summary()["setup"]["adaptive"]["columns"]
    V, sigma, _ = _lyapunov(result, robot)
    dV = np.diff(V)
    assert dV.max() <= 1e-3 * -dV.min()
    KD, dt = np.asarray(result.controller["KD"]), result.sim.settings.dt
    dissipated = np.sum(np.einsum("ni,ij,nj->n", sigma[:-1], KD, sigma[:-1])) * dt
    np.testing.assert_allclose(dissipated, V[0] - V[-1], rtol=0.01)
    frozen = experiments.run(
        "adaptive_ppp", robot=robot, Gamma=[0.0] * len(result.controller["parameters"])
    )
    error = np.abs(result.sim.signals["q_d"] - result.sim.q)
    still = np.abs(frozen.sim.signals["q_d"] - frozen.sim.q)
    last, first = result.sim.t >= result.sim.t[-1] - 2.0, result.sim.t <= 2.0
    assert error[last].max() < 0.25 * error[first].max()
    assert error[last].max() < 0.25 * still[last].max()


def test_derived_adaptive_on_the_damped_link_balances_its_lyapunov_function(link):
    """On link1dof itself the joint damping F is outside Pinocchio's regressor; the same
    algebra gives V̇ = −σᵀ (K_D + F) σ + σᵀ F q̇_r (no longer signed): V(T) − V(0) is the
    integral of that, and dropping the F q̇_r term would not balance."""
    result = experiments.run("adaptive_ppp", robot="link1dof")
    V, sigma, dq_r = _lyapunov(result, link)
    KD, dt = np.asarray(result.controller["KD"]), result.sim.settings.dt
    F = np.diag(link.model.damping)
    rate = -np.einsum("ni,ij,nj->n", sigma, KD + F, sigma) + np.einsum(
        "ni,ij,nj->n", sigma, F, dq_r
    )
    np.testing.assert_allclose(np.sum(rate[:-1]) * dt, V[-1] - V[0], atol=0.01 * V[0])
    supply = np.sum(np.einsum("ni,ij,nj->n", sigma, F, dq_r)[:-1]) * dt
    assert abs(supply) > 0.05 * V[0]


def test_cli_runs_the_adaptive_family_on_link1dof(tmp_path):
    from ppp_pin.cli import main

    out = tmp_path / "out"
    assert main(["run", "adaptive_ppp", "--robot", "link1dof", "--out", str(out), "--no-plot"]) == 0
    summary = json.loads((out / "adaptive_ppp.json").read_text())
    assert summary["robot"] == "link1dof" and summary["setup"]["adaptive"]["columns"]
    relative = summary["metrics"]["parameter_error_relative"]
    assert len(relative) == len(summary["setup"]["adaptive"]["columns"])
