"""Interaction control (report §11-15) against the steady states theory predicts.

Every expected value is computed here from the gains and the environment recorded in the
result's JSON (``controller``, ``environment``), never copied from a run; the logged arrays
are checked against the equations of motion and against the laws' own differential equations.
"""

from __future__ import annotations

import numpy as np
import pytest

import ppp_pin
from ppp_pin import dynamics, experiments, kinematics
from ppp_pin.control.interaction import (
    Admittance,
    AdmittanceController,
    ForceControl,
    ForceController,
)
from ppp_pin.errors import GainError
from ppp_pin.state import RobotState
from ppp_pin.trajectory import Constant

NAMES = (
    "compliance_free",
    "compliance_contact",
    "impedance_free",
    "impedance_contact",
    "admittance_free",
    "admittance_contact",
    "force_control",
    "parallel_force_position",
)
# settling: |error| below this at the end of the default run [m]. The slowest closed-loop decay
# rate of any set-up is 6.4 1/s (compliance along x: 7.76 s² + 100 s + 500; impedance and
# admittance free 10 1/s, parallel inner loop 8.0 1/s) and every run lasts ≥ 1.8 s after its
# last motion or its first contact, so what is left of a transient is below e^-11 of it.
X_TOL = 1e-5
F_TOL = 1e-3  # [N]


@pytest.fixture(scope="module")
def ppp() -> ppp_pin.Robot:
    return ppp_pin.load_robot()


@pytest.fixture(scope="module")
def runs(default_run) -> dict[str, experiments.ExperimentResult]:
    return {name: default_run(name) for name in NAMES}


def recorded(result):
    """Gains (as arrays) and the environment of a result, read back from its JSON summary."""
    summary = result.summary()
    gains = {k: np.array(v) for k, v in summary["controller"].items() if isinstance(v, list)}
    env = summary["environment"]
    n = np.array(env["normal"])
    return gains, env["stiffness"], n, np.array(env["rest_position"]), summary


def series_balance(k_robot, x_d, K, n, x_r):
    """x_e of a robot spring k_robot (scalar along n) pulling to x_d against the plane."""
    along = (k_robot * (n @ x_d) + K * (n @ x_r)) / (k_robot + K)
    return x_d + (along - n @ x_d) * n


def final_reference(result):
    config = result.config
    return np.array([config.x_waypoints[-1], config.y_waypoints[-1], config.z_waypoints[-1]])


# --- free motion: no force, the reference is reached ---------------------------------------


@pytest.mark.parametrize("name", ["compliance_free", "impedance_free", "admittance_free"])
def test_free_motion_reaches_x_d_without_touching(runs, name):
    result = runs[name]
    _, _, n, x_r, _ = recorded(result)
    x_d = (
        np.asarray(result.config.x_d) if name.startswith("compliance") else final_reference(result)
    )
    assert n @ (x_d - x_r) < 0  # the set-up is free by construction ...
    assert np.all(result.sim.h_e == 0.0)  # ... and the transient never touches the plane
    np.testing.assert_allclose(result.sim.x[-1], x_d, atol=X_TOL)


def test_impedance_and_admittance_track_exactly_in_free_motion(runs):
    for name in ("impedance_free", "admittance_free"):
        sim = runs[name].sim
        assert np.abs(sim.signals["x_d"] - sim.x).max() < 1e-4
        assert not sim.saturated


# --- contact: the spring balance with each scheme's own stiffness ----------------------------


@pytest.mark.parametrize(
    ("name", "stiffness_gain"),
    [("compliance_contact", "Kp"), ("impedance_contact", "Kp"), ("admittance_contact", "Kpt")],
)
def test_contact_balance_with_the_schemes_own_stiffness(runs, name, stiffness_gain):
    result = runs[name]
    gains, K, n, x_r, _ = recorded(result)
    k_robot = float(n @ gains[stiffness_gain] @ n)
    x_d = (
        np.asarray(result.config.x_d) if name.startswith("compliance") else final_reference(result)
    )
    expected = series_balance(k_robot, x_d, K, n, x_r)
    np.testing.assert_allclose(result.sim.x[-1], expected, atol=X_TOL)
    force = result.sim.h_e[-1]
    # K_robot (x_d − x_e) = K (x_e − x_r) along n, and the environment's force is that spring's
    np.testing.assert_allclose(n @ force, k_robot * (n @ (x_d - result.sim.x[-1])), atol=F_TOL)
    np.testing.assert_allclose(force, K * (n @ (result.sim.x[-1] - x_r)) * n, atol=1e-9)
    assert n @ force > 1.0


def test_admittance_compliant_frame_meets_the_end_effector_at_rest(runs):
    sim = runs["admittance_contact"].sim
    np.testing.assert_allclose(sim.signals["x_t"][-1], sim.x[-1], atol=X_TOL)


def test_admittance_compliant_frame_obeys_its_impedance_equation(runs):
    """From the logs: M_t z̈ + K_Dt ż + K_Pt z = h_e with z = x_d − x_t (semi-implicit Euler)."""
    result = runs["admittance_contact"]
    gains, *_ = recorded(result)
    sim, dt = result.sim, result.sim.settings.dt
    z = sim.signals["x_d"] - sim.signals["x_t"]
    dz = np.vstack([np.zeros((1, 3)), np.diff(z, axis=0) / dt])  # ż_k = (z_k − z_{k−1}) / dt
    ddz = np.diff(dz, axis=0) / dt  # z̈_k = (ż_{k+1} − ż_k) / dt
    lhs = ddz @ gains["Mt"].T + dz[:-1] @ gains["Kdt"].T + z[:-1] @ gains["Kpt"].T
    np.testing.assert_allclose(lhs, sim.h_e[:-1], atol=1e-6)
    assert sim.h_e[:, 1].max() > 10.0  # the equation is exercised in contact


# --- §11's joint limits: the chosen policy and the limits-respecting variants ---------------


@pytest.mark.parametrize("name", ["compliance_free", "compliance_contact"])
def test_compliance_records_the_d3_excursion_it_reproduces(runs, ppp, name):
    result = runs[name]
    summary = result.summary()
    assert summary["joint_limits"] == "record"
    q_final = kinematics.inverse(ppp, result.sim.x[-1], tol=np.inf)
    events = {event["joint"]: event for event in summary["limit_events"]}
    assert set(events) == {"d3"}
    assert events["d3"]["side"] == "upper"
    np.testing.assert_allclose(events["d3"]["limit"], ppp.q_upper[2])
    np.testing.assert_allclose(events["d3"]["worst_value"], q_final[2], atol=1e-3)
    assert q_final[2] > ppp.q_upper[2] + 0.03
    assert any("d3" in note and "joint limits" in note for note in summary["notes"])


def test_compliance_with_end_stops_rests_on_the_limit_without_force(ppp):
    result = experiments.run("compliance_contact", joint_limits="stop", duration=2.0)
    np.testing.assert_allclose(result.sim.q[-1, 2], ppp.q_upper[2], atol=1e-9)
    assert result.sim.q[:, 2].max() <= ppp.q_upper[2] + 1e-12
    # the plane's rest position is the end stop: no penetration, the stop takes the load
    assert result.sim.h_e[:, 1].max() < 1e-9


def test_compliance_variant_inside_the_limits_balances(ppp):
    result = experiments.run(
        "compliance_contact",
        x_d=(0.3, 0.35, 0.3),
        rest_position=(0.3, 0.3, 0.3),
        joint_limits="error",  # any excursion would raise
    )
    gains, K, n, x_r, summary = recorded(result)
    expected = series_balance(float(n @ gains["Kp"] @ n), np.array([0.3, 0.35, 0.3]), K, n, x_r)
    np.testing.assert_allclose(result.sim.x[-1], expected, atol=X_TOL)
    assert summary["limit_events"] == []
    assert not any("joint limits" in note for note in summary["notes"])


# --- §14, §15: force control ------------------------------------------------------------------


def test_force_control_reaches_f_d_and_x_r_plus_f_d_over_K(runs):
    result = runs["force_control"]
    _, K, n, x_r, summary = recorded(result)
    f_d = np.asarray(result.config.f_d)
    np.testing.assert_allclose(result.sim.h_e[-1], f_d, atol=F_TOL)
    np.testing.assert_allclose(n @ result.sim.x[-1], n @ x_r + (n @ f_d) / K, atol=X_TOL)
    # along x and z f_d − f_e ≡ 0: the bumpless integrator holds the start position
    free = np.eye(3) - np.outer(n, n)
    np.testing.assert_allclose(free @ result.sim.x[-1], free @ result.config.x_0, atol=1e-9)
    assert summary["metrics"]["identity"] == "K x_e = K x_r + f_d"


def test_force_control_identity_of_figure_31_component_by_component(runs):
    result = runs["force_control"]
    _, K, n, x_r, _ = recorded(result)
    K_matrix = K * np.outer(n, n)
    lhs, rhs = result.arrays["identity_lhs"], result.arrays["identity_rhs"]
    np.testing.assert_allclose(lhs, result.sim.x @ K_matrix.T, atol=1e-12)
    np.testing.assert_allclose(rhs[-1], K_matrix @ x_r + np.asarray(result.config.f_d))
    np.testing.assert_allclose(lhs[-1], rhs[-1], atol=1e-2)  # [N]: K · 10 µm


def test_parallel_reaches_f_d_along_y_and_x_d_along_x_and_z(runs):
    result = runs["parallel_force_position"]
    _, K, n, x_r, _ = recorded(result)
    f_d, x_d = np.asarray(result.config.f_d), np.asarray(result.config.x_d)
    np.testing.assert_allclose(result.sim.h_e[-1], f_d, atol=F_TOL)
    np.testing.assert_allclose(n @ result.sim.x[-1], n @ x_r + (n @ f_d) / K, atol=X_TOL)
    free = np.eye(3) - np.outer(n, n)
    np.testing.assert_allclose(free @ result.sim.x[-1], free @ x_d, atol=X_TOL)


def test_parallel_identity_of_figure_35_component_by_component(runs):
    """x_e = x_d + C_F (K (x_r − x_e) + f_d) at rest, C_F rebuilt from the recorded gains.

    C_F = K_F + K_I/s: its P part acts on the linear force law K (x_r − x_e) + f_d, its
    integral part is x_I(0) + ∫ K_I (f_d − f_e) dt over the measured force (zero before
    contact), summed here from the logs.
    """
    result = runs["parallel_force_position"]
    gains, K, n, x_r, _ = recorded(result)
    sim, dt = result.sim, result.sim.settings.dt
    f_d = np.asarray(result.config.f_d)
    K_matrix = K * np.outer(n, n)
    x_I = np.asarray(result.config.x_I0) + dt * gains["Ki"] @ (f_d - sim.h_e[:-1]).sum(axis=0)
    x_e = sim.x[-1]
    rhs = sim.signals["x_d"][-1] + gains["Kf"] @ (K_matrix @ (x_r - x_e) + f_d) + x_I
    assert sim.h_e[-1] @ n > 0  # at rest in contact
    for axis in range(3):
        np.testing.assert_allclose(x_e[axis], rhs[axis], atol=X_TOL)
    np.testing.assert_allclose(
        result.arrays["identity_rhs"], sim.signals["x_d"] + sim.signals["x_F"], atol=1e-12
    )
    np.testing.assert_allclose(result.arrays["identity_lhs"], sim.x, atol=1e-12)


def test_force_controller_integrates_C_F_from_the_measured_force(runs):
    """x_F[k] = K_F (f_d − f_e[k]) + x_I(0) + dt Σ_{j<k} K_I (f_d − f_e[j]), from the logs."""
    for name in ("force_control", "parallel_force_position"):
        result = runs[name]
        gains, *_ = recorded(result)
        sim, dt = result.sim, result.sim.settings.dt
        error = sim.signals["f_d"] - sim.h_e
        x_I0 = sim.signals["x_F"][0] - gains["Kf"] @ error[0]
        if result.config.x_I0 is None:  # bumpless: the position loop starts at x_e(0)
            np.testing.assert_allclose(sim.signals["x_F"][0], sim.x[0], atol=1e-12)
        else:
            np.testing.assert_allclose(x_I0, result.config.x_I0, atol=1e-12)
        integral = np.vstack([np.zeros(3), dt * np.cumsum(error @ gains["Ki"].T, axis=0)[:-1]])
        np.testing.assert_allclose(
            sim.signals["x_F"], error @ gains["Kf"].T + x_I0 + integral, atol=1e-9
        )


def test_parallel_set_point_step_would_fall_through_the_z_limit(ppp):
    """Why §15 ramps x_d: with a bare step d2 cannot stop the descent within ±50 N."""
    result = experiments.run(
        "parallel_force_position", x_d_ramp=0.0, duration=1.0, joint_limits="record"
    )
    assert result.sim.saturated
    assert result.sim.q[:, 1].min() < ppp.q_lower[1]


# --- the plant's equations of motion hold on the logs, contact included ----------------------


@pytest.mark.parametrize("name", ["compliance_contact", "impedance_contact", "force_control"])
def test_logs_satisfy_the_equations_of_motion_in_contact(runs, ppp, name):
    """B q̈ + C q̇ + g = τ − J_Pᵀ h_e with q̈ = (q̇[k+1] − q̇[k]) / dt (semi-implicit Euler)."""
    sim = runs[name].sim
    assert sim.settings.integrator == "euler"
    assert sim.settings.joint_limits != "stop" or sim.limit_events == ()
    dt = sim.settings.dt
    rows = np.flatnonzero(sim.h_e[:-1, 1] > 0)
    assert rows.size > 100
    worst = 0.0
    for k in rows[:: max(1, rows.size // 200)]:
        q, dq = sim.q[k], sim.dq[k]
        ddq = (sim.dq[k + 1] - dq) / dt
        J_P = kinematics.geometric_jacobian(ppp, q)[:3]
        lhs = dynamics.mass_matrix(ppp, q) @ ddq + dynamics.coriolis_matrix(ppp, q, dq) @ dq
        lhs = lhs + dynamics.gravity(ppp, q)
        worst = max(worst, np.abs(lhs - (sim.tau[k] - J_P.T @ sim.h_e[k])).max())
    assert worst < 1e-9


# --- saturation ------------------------------------------------------------------------------


def test_compliance_asks_more_than_50_on_d3_and_is_clipped(runs, ppp):
    result = runs["compliance_contact"]
    gains, *_ = recorded(result)
    summary = result.summary()
    x_0 = np.asarray(result.config.x_0)
    J_P = kinematics.geometric_jacobian(ppp, result.sim.q[0])[:3]
    asked = dynamics.gravity(ppp, result.sim.q[0]) + J_P.T @ gains["Kp"] @ (result.config.x_d - x_0)
    np.testing.assert_allclose(result.sim.tau_command[0], asked, atol=1e-9)
    assert asked[2] > 100.0
    np.testing.assert_allclose(result.sim.tau[0], np.clip(asked, -50, 50), atol=1e-12)
    assert np.abs(result.sim.tau).max() <= 50.0
    assert summary["saturated"] is True
    assert any("saturation" in note and "d3" in note for note in summary["notes"])


def test_trajectory_experiments_stay_within_the_torque_and_joint_limits(runs):
    for name in (
        "impedance_free",
        "impedance_contact",
        "admittance_free",
        "admittance_contact",
        "force_control",
        "parallel_force_position",
    ):
        summary = runs[name].summary()
        assert summary["saturated"] is False, name
        assert summary["limit_events"] == [], name
        assert not any("saturation" in note for note in summary["notes"]), name


# --- the laws' interfaces ----------------------------------------------------------------------


def test_laws_validate_masses_and_the_parallel_reference(ppp):
    with pytest.raises(GainError, match="Mt"):
        Admittance(model=ppp, Mt=0.0, Kdt=1.0, Kpt=1.0, Kp=1.0, Kd=1.0)
    law = ForceControl(model=ppp, Md=1.0, Kd=1.0, Kp=1.0, Kf=0.0, Ki=0.0, parallel=True)
    with pytest.raises(ValueError, match="needs an x_d"):
        ForceController(law=law, f_d=Constant((0.0, 1.0, 0.0)))


def test_admittance_controller_reset_restarts_the_compliant_frame(ppp):
    law = Admittance(model=ppp, Mt=1.0, Kdt=10.0, Kpt=100.0, Kp=100.0, Kd=20.0)
    controller = AdmittanceController(law=law, reference=Constant((0.2, 0.2, 0.2502)))
    state = RobotState(ppp, np.zeros(3), np.zeros(3), h_e=[0.0, 5.0, 0.0])
    times = np.array([0.0, 0.001, 0.002])
    controller.reset(times)
    for t in times:
        controller.command(float(t), state)
    first, _, moved = controller.signals()["x_t"]
    assert moved[1] < first[1]  # pushed by the environment, Σ_t gives way
    controller.reset(times[:1])
    controller.command(0.0, state)
    np.testing.assert_array_equal(controller.signals()["x_t"][0], first)


def test_force_control_results_save_identity_arrays_and_plot(runs, tmp_path):
    paths = runs["force_control"].save(tmp_path)
    with np.load(paths["npz"]) as arrays:
        for key in ("identity_lhs", "identity_rhs", "f_d", "x_F", "h_e"):
            assert arrays[key].shape == (len(runs["force_control"].sim.t), 3)
    assert paths["png"].stat().st_size > 10_000
