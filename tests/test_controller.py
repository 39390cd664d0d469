"""The controller protocol, the plain-function adapter, sampled references, the one settings
object and the experiment registry."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

import ppp_pin
from ppp_pin import experiments
from ppp_pin.control.controller import Controller, FunctionController, as_controller
from ppp_pin.control.joint import JointPD, JointTracking
from ppp_pin.control.references import JointReference, SampledReference, TaskReference
from ppp_pin.errors import DimensionError, ExperimentError, InvalidArgumentError
from ppp_pin.experiments import RunConfig
from ppp_pin.sim import SimulationSettings, simulate
from ppp_pin.state import RobotState
from ppp_pin.trajectory import Constant, CubicSpline, Sinusoid


@pytest.fixture(scope="module")
def ppp() -> ppp_pin.Robot:
    return ppp_pin.load_robot()


def test_a_plain_function_is_a_controller(ppp):
    """τ = Kp (q_d − q) − Kd q̇ + g written as a function gives the JointPD run's arrays."""
    q_d, Kp, Kd = np.array([0.05, 0.05, 0.05]), 400.0, 80.0

    def pd(t, q, dq, h_e):
        g = ppp_pin.dynamics.gravity(ppp, q)
        return Kp * (q_d - q) - Kd * dq + g, {"q_d": q_d}

    law = JointPD(model=ppp, Kp=Kp, Kd=Kd)
    by_function = simulate(ppp, pd, np.zeros(3), duration=0.2, torque_limit=np.inf)
    by_law = simulate(
        ppp, JointTracking(law, Constant(tuple(q_d))), np.zeros(3), duration=0.2,
        torque_limit=np.inf,
    )
    np.testing.assert_allclose(by_function.q, by_law.q, atol=1e-12)
    np.testing.assert_array_equal(by_function.signals["q_d"], by_law.signals["q_d"])
    assert isinstance(as_controller(pd), FunctionController)
    assert isinstance(JointTracking(law, Constant((0.0,) * 3)), Controller)


def test_an_old_style_controller_object_is_reset_and_called(ppp):
    class Old:
        resets = 0

        def reset(self):
            Old.resets += 1

        def __call__(self, t, q, dq, h_e):
            return np.zeros(3), {"t": np.array([t])}

    sim = simulate(ppp, Old(), np.zeros(3), duration=0.01, torque_limit=np.inf)
    assert Old.resets == 1
    np.testing.assert_allclose(sim.signals["t"][:, 0], sim.t)


def test_a_controller_of_the_wrong_shape_is_named(ppp):
    with pytest.raises(DimensionError, match=r"shape \(2,\) at t = 0.0000 s; expected \(3,\)"):
        simulate(ppp, lambda t, q, dq, h: np.zeros(2), np.zeros(3), duration=0.01)
    with pytest.raises(DimensionError, match="must return 3 joint torques"):
        simulate(ppp, lambda t, q, dq, h: "torque", np.zeros(3), duration=0.01)
    with pytest.raises(DimensionError, match=r"shape \(\) at t = 0.0000 s"):
        simulate(ppp, lambda t, q, dq, h: 1.0, np.zeros(3), duration=0.01)
    with pytest.raises(InvalidArgumentError, match="reset/command/signals"):
        simulate(ppp, object(), np.zeros(3), duration=0.01)

    class Short(JointTracking):
        def signals(self):
            return {"q_d": np.zeros((2, 3))}

    with pytest.raises(DimensionError, match="one row per sample"):
        simulate(ppp, Short(JointPD(model=ppp, Kp=1.0, Kd=1.0), Constant((0,) * 3)),
                 np.zeros(3), duration=0.01)  # fmt: skip


def test_sampled_reference_gives_the_trajectory_at_every_time():
    spline = CubicSpline(times=(0.0, 1.0), waypoints=((0.0, 0.0, 0.0), (0.1, 0.2, 0.3)))
    times = np.linspace(0.0, 1.0, 11)
    sampled = SampledReference(spline, JointReference, times, 3)
    for t in [*times.tolist(), 0.123]:  # sample times, and one between them
        expected = spline(t)
        for got, want in zip(sampled.at(t), expected):
            np.testing.assert_allclose(got, want, atol=1e-15)
    constant = SampledReference(Constant((1.0, 2.0, 3.0)), TaskReference, times, 3)
    assert constant.at(times[5]) is constant.at(times[7])
    np.testing.assert_array_equal(constant.at(0.55).x, [1.0, 2.0, 3.0])
    with pytest.raises(DimensionError, match="has 3 components; the law needs 6"):
        SampledReference(spline, TaskReference, times, 6)


def test_references_are_checked_and_read_only():
    reference = JointReference([0.1, 0.2])
    np.testing.assert_array_equal(reference.dq, [0.0, 0.0])
    with pytest.raises(ValueError, match="read-only"):
        reference.q[0] = 1.0
    with pytest.raises(DimensionError, match=r"^TaskReference.dx must have shape \(3,\)"):
        TaskReference([0.0, 0.0, 0.0], [0.0, 0.0])


def test_the_deprecated_calls_warn_and_agree_with_the_new_ones(ppp):
    law = JointPD(model=ppp, Kp=[100.0, 200.0, 300.0], Kd=10.0)
    q, dq, q_d = np.array([0.01, 0.02, 0.03]), np.array([0.1, 0.0, -0.1]), np.zeros(3)
    new = law.torque(RobotState(ppp, q, dq), JointReference(q_d))
    with pytest.warns(DeprecationWarning, match=r"JointPD.torque\(q, dq, q_d\) is deprecated"):
        old = law.torque(q, dq, q_d)
    np.testing.assert_array_equal(old, new)
    with pytest.warns(DeprecationWarning, match="feedforward"):
        JointTracking(law, Constant((0.0,) * 3), feedforward=True)


def test_one_settings_object_for_simulate_and_the_experiments(ppp):
    assert issubclass(RunConfig, SimulationSettings)
    config = experiments.config("joint_pd_gravity", duration=0.2)
    args = (ppp, JointTracking(JointPD(model=ppp, Kp=400.0, Kd=80.0), Constant(config.q_d)))
    by_settings = simulate(*args, np.zeros(3), settings=config)
    by_keywords = simulate(*args, np.zeros(3), **config.sim_kwargs())
    np.testing.assert_array_equal(by_settings.q, by_keywords.q)
    assert type(by_settings.settings) is SimulationSettings
    assert by_settings.settings == SimulationSettings(duration=0.2, torque_limit=50.0)
    with pytest.raises(ValueError, match="integrator must be one of"):
        SimulationSettings(duration=1.0, integrator="midpoint")
    with pytest.raises(ExperimentError, match="integrator must be one of"):
        experiments.config("joint_pd_gravity", integrator="midpoint")
    replaced = simulate(*args, np.zeros(3), settings=config, duration=0.1)
    assert replaced.settings.duration == 0.1 and len(replaced.t) == 101


def test_the_registry_names_every_experiment_once_with_its_configuration():
    seen = set()
    for spec in experiments.specs():
        assert spec.name not in seen
        seen.add(spec.name)
        config = spec.config()
        assert isinstance(config, RunConfig), spec.name
        assert dataclasses.replace(config) == config
        assert experiments.get(spec.name) is spec
    assert len(seen) == len(experiments.names()) == 23
    assert experiments.config("joint_pd_no_gravity").gravity_compensation is False
    assert experiments.config("joint_inverse_dynamics_mismatch").mass_scale == 0.8
    with pytest.raises(ExperimentError, match="valid names: joint_pd_gravity"):
        experiments.get("joint_pd")


def test_a_sine_tracking_run_logs_the_sampled_reference(ppp):
    reference = Sinusoid(amplitude=(0.01, 0.01, 0.01), omega=2.0)
    law = JointPD(model=ppp, Kp=400.0, Kd=80.0)
    sim = simulate(ppp, JointTracking(law, reference), np.zeros(3), duration=0.1)
    np.testing.assert_allclose(sim.signals["q_d"], reference.sample(sim.t)[0], atol=0)
