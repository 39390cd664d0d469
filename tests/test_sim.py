"""The simulator: equations of motion in the log, integrator order, saturation, joint limits,
divergence and determinism."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from ppp_pin import dynamics, load_robot
from ppp_pin.errors import SimulationError
from ppp_pin.robot import urdf_path
from ppp_pin.sim import simulate


class Law:
    """A test controller: tau = f(t, q, dq), no signals."""

    def __init__(self, function):
        self.function = function

    def reset(self) -> None:
        pass

    def __call__(self, t, q, dq, h_e):
        return self.function(t, q, dq), {}


@pytest.fixture(scope="module")
def ppp():
    return load_robot()


@pytest.fixture(scope="module")
def link():
    return load_robot(urdf_path("link1dof"))


def _varying(t, q, dq):
    """A smooth, state-dependent torque that keeps the PPP inside its range."""
    return np.array([5 * np.sin(3 * t), 47.8728 + 3 * np.cos(2 * t), -4 * np.sin(5 * t)]) - 20 * q


def test_euler_log_satisfies_equations_of_motion(ppp):
    # Semi-implicit Euler: dq[k+1] = dq[k] + dt qdd(q[k], dq[k], tau[k]) exactly, so
    # B (dq[k+1] - dq[k]) / dt + C dq + g = tau with B, C, g from CRBA / RNEA, not ABA.
    dt = 1e-3
    sim = simulate(ppp, Law(_varying), np.zeros(3), duration=0.3, dt=dt, joint_limits="error")
    for k in range(0, len(sim.t) - 1, 37):
        q, dq, tau = sim.q[k], sim.dq[k], sim.tau[k]
        ddq = (sim.dq[k + 1] - sim.dq[k]) / dt
        lhs = (
            dynamics.mass_matrix(ppp, q) @ ddq
            + dynamics.coriolis_matrix(ppp, q, dq) @ dq
            + dynamics.gravity(ppp, q)
        )
        np.testing.assert_allclose(lhs, tau, atol=1e-9)
        np.testing.assert_allclose(sim.q[k + 1], q + dt * sim.dq[k + 1], atol=1e-12)


def test_euler_log_with_damping_on_the_link(link):
    # The 1-DoF link: I qdd + F qd + G sin q = tau with I, F, G from the URDF's numbers.
    m, l_c = 2.0, 0.3
    inertia = m / 12 * (0.6**2 + 0.04**2) + m * l_c**2
    F, G = 0.5, m * 9.81 * l_c
    dt = 1e-3
    sim = simulate(
        link, Law(lambda t, q, dq: np.array([2 * np.sin(4 * t)])), [0.4], duration=0.5, dt=dt
    )
    ddq = np.diff(sim.dq[:, 0]) / dt
    q, dq, tau = sim.q[:-1, 0], sim.dq[:-1, 0], sim.tau[:-1, 0]
    np.testing.assert_allclose(inertia * ddq + F * dq + G * np.sin(q), tau, atol=1e-9)


def test_rk4_integrates_the_held_torque_exactly_on_the_ppp(ppp):
    # On the PPP q'' = B^-1 (tau - g) depends on neither q nor dq (B, g constant, C = 0, no
    # damping, no contact), so with tau held over each step RK4 is exact for that step:
    # dq[k+1] = dq[k] + dt a_k and q[k+1] = q[k] + dt dq[k] + dt^2 / 2 a_k, a_k = B^-1 (tau[k] - g),
    # B and g from CRBA / RNEA. (Semi-implicit Euler misses the q identity by ~1e-6 m here.)
    dt = 1e-3
    sim = simulate(
        ppp, Law(_varying), np.zeros(3), duration=0.3, dt=dt, integrator="rk4", joint_limits="error"
    )
    B = dynamics.mass_matrix(ppp, np.zeros(3))
    g = dynamics.gravity(ppp, np.zeros(3))
    a = np.linalg.solve(B, (sim.tau[:-1] - g).T).T
    np.testing.assert_allclose(sim.dq[1:], sim.dq[:-1] + dt * a, rtol=0, atol=1e-12)
    np.testing.assert_allclose(
        sim.q[1:], sim.q[:-1] + dt * sim.dq[:-1] + 0.5 * dt**2 * a, rtol=0, atol=1e-12
    )
    assert np.max(np.abs(sim.tau - g)) > 1.0  # the torque varies: the identity is exercised


def test_integrator_convergence_orders(link):
    # Free swing of the damped link under gravity, constant (zero) torque: no hold error.
    def final_state(integrator, dt):
        sim = simulate(
            link,
            Law(lambda t, q, dq: np.zeros(1)),
            [1.0],
            duration=0.4,
            dt=dt,
            integrator=integrator,
            joint_limits="error",
        )
        return np.array([sim.q[-1, 0], sim.dq[-1, 0]])

    reference = final_state("rk4", 1e-4)
    for integrator, order in (("euler", 1), ("rk4", 4)):
        errors = [np.linalg.norm(final_state(integrator, dt) - reference) for dt in (0.02, 0.01)]
        measured = np.log2(errors[0] / errors[1])
        assert abs(measured - order) < 0.3, (integrator, measured)


def test_deterministic(ppp):
    runs = [
        simulate(ppp, Law(_varying), np.zeros(3), duration=0.2, integrator=i)
        for i in ("euler", "euler", "rk4", "rk4")
    ]
    for a, b in (runs[:2], runs[2:]):
        for key in ("q", "dq", "tau", "x"):
            assert np.array_equal(getattr(a, key), getattr(b, key))


def test_saturation_clips_and_records(ppp):
    demand = np.array([100.0, -80.0, 10.0])
    sim = simulate(
        ppp,
        Law(lambda t, q, dq: demand),
        np.zeros(3),
        duration=0.01,
        torque_limit=50.0,
        joint_limits="record",
    )
    np.testing.assert_array_equal(sim.tau[0], [50.0, -50.0, 10.0])
    np.testing.assert_array_equal(sim.tau_command[0], demand)
    assert sim.saturated and sim.saturation_fraction == 1.0
    unsaturated = simulate(
        ppp,
        Law(lambda t, q, dq: demand),
        np.zeros(3),
        duration=0.01,
        torque_limit=np.inf,
        joint_limits="record",
    )
    assert not unsaturated.saturated


def _push_d1(t, q, dq):
    """Push d1 towards its upper limit 0.2 m, hold the others against gravity."""
    return np.array([20.0, 47.8728, 0.0])


def test_joint_limit_stop(ppp):
    sim = simulate(ppp, Law(_push_d1), np.zeros(3), duration=0.6, joint_limits="stop")
    upper = ppp.q_upper[0]
    assert np.max(sim.q[:, 0]) <= upper + 1e-12
    hit = np.flatnonzero(sim.q[:, 0] >= upper)[0]
    np.testing.assert_allclose(sim.q[hit:, 0], upper)
    np.testing.assert_allclose(sim.dq[hit:, 0], 0.0)
    (event,) = sim.limit_events
    assert (event.joint, event.side, event.limit) == ("d1", "upper", upper)
    # free travel with a = 20 / 7.76 m/s^2 reaches 0.2 m at t = sqrt(2 * 0.2 / a)
    assert event.first_time == pytest.approx(np.sqrt(2 * upper * 7.76 / 20), abs=2e-3)


def test_joint_limit_record(ppp):
    sim = simulate(ppp, Law(_push_d1), np.zeros(3), duration=0.6, joint_limits="record")
    (event,) = sim.limit_events
    worst = np.max(sim.q[:, 0])
    assert worst > 0.2 + 0.1
    assert event.worst_value == pytest.approx(worst)
    assert event.to_dict()["excess"] == pytest.approx(worst - 0.2)


def test_joint_limit_error(ppp):
    with pytest.raises(SimulationError, match=r"'d1' left its range at t = 0\.\d+ s"):
        simulate(ppp, Law(_push_d1), np.zeros(3), duration=0.6, joint_limits="error")


@pytest.mark.filterwarnings("ignore:overflow encountered:RuntimeWarning")  # the law's own 1e6 dq
def test_divergence_raises_naming_time_and_state(ppp):
    runaway = Law(lambda t, q, dq: 1e6 * dq)  # huge negative damping
    with pytest.raises(SimulationError, match=r"diverged at t = [\d.]+ s: q = \[.*\], dq = "):
        simulate(
            ppp,
            runaway,
            np.zeros(3),
            [0.01, 0.0, 0.0],
            duration=1.0,
            torque_limit=np.inf,
            joint_limits="record",
        )


def test_nan_torque_raises_naming_time_and_state(ppp):
    bad = Law(lambda t, q, dq: np.array([np.nan, 0.0, 0.0]) if t >= 0.005 else np.zeros(3))
    with pytest.raises(SimulationError, match=r"non-finite torque at t = 0\.0050 s.*q = \["):
        simulate(ppp, bad, np.zeros(3), duration=0.1)


def test_end_effector_position_logged(ppp):
    sim = simulate(ppp, Law(_varying), np.zeros(3), duration=0.05)
    model, data = ppp.model, ppp.data
    for k in (0, len(sim.t) - 1):
        pin.framesForwardKinematics(model, data, sim.q[k])
        np.testing.assert_allclose(sim.x[k], data.oMf[ppp.ee_frame_id].translation, atol=1e-12)


def test_a_duration_that_is_not_a_whole_number_of_steps_is_refused():
    """round(1.0 / 0.3) = 3 steps would simulate 0.9 s while recording 1.0 s."""
    from ppp_pin.sim import SimulationSettings

    with pytest.raises(ValueError, match=r"nearest valid durations: 0\.9 s or 1\.2 s"):
        SimulationSettings(duration=1.0, dt=0.3)
    assert SimulationSettings(duration=0.9, dt=0.3).steps == 3


def _runaway_then(failure):
    """A law that runs away at t = 0.01 s (|dq| > 1e6 long before its block ends), then,
    once the state it is given is no longer finite or small, fails with ``failure``."""

    def law(t, q, dq):
        if not np.all(np.abs(dq) < 1e7):
            raise failure
        return np.array([1e12 if t >= 0.01 else 0.0, 47.8728, 0.0])

    return Law(law)


@pytest.mark.filterwarnings("ignore:overflow encountered:RuntimeWarning")
@pytest.mark.parametrize(
    "failure",
    [SimulationError("the controller's own complaint"), ValueError("q must be finite")],
    ids=["its own SimulationError", "a ValueError"],
)
def test_a_controller_failing_after_a_runaway_reports_the_runaway(ppp, failure):
    """The runaway is found at the end of its block of 128 rows; a controller that fails on
    the runaway's state before then is reported as the runaway (its time and state), as the
    step-by-step check would have stopped the run there, without the controller's error as
    context."""
    with pytest.raises(SimulationError, match=r"diverged at t = 0\.01\d\d s") as caught:
        simulate(
            ppp,
            _runaway_then(failure),
            np.zeros(3),
            duration=1.0,
            torque_limit=np.inf,
            joint_limits="record",
        )
    assert caught.value is not failure
    assert caught.value.__suppress_context__ and caught.value.__cause__ is None
