"""A state outside the physical envelope is a SimulationError, and `settled` is honest
(ppp_pin.envelope). References: the URDF read by yourdfpy, closed forms for the PPP."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
import yourdfpy

from ppp_pin import envelope, experiments, load_robot
from ppp_pin.cli import main
from ppp_pin.errors import SimulationError
from ppp_pin.sim import LimitEvent


@pytest.fixture(scope="module")
def ppp():
    return load_robot()


@pytest.fixture(scope="module")
def urdf(ppp):
    return yourdfpy.URDF.load(str(ppp.urdf), load_meshes=False, build_scene_graph=True)


def _moving(urdf):
    return [joint for joint in urdf.robot.joints if joint.type == "prismatic"]


def test_the_two_reported_divergences_exit_1_naming_time_joint_and_value(tmp_path, capsys):
    out = str(tmp_path)
    stiff = ["--set", "Kp=1e9", "--set", "Kd=0", "--set", "torque_limit=1e12"]
    assert main(["run", "joint_pd_gravity", "--out", out, *stiff]) == 1
    err = capsys.readouterr().err
    assert "diverged" in err and "t = 0.0020 s" in err and "'d1'" in err and "-12.68" in err
    assert main(["run", "compliance_contact", "--out", out, "--set", "stiffness=1e9"]) == 1
    err = capsys.readouterr().err
    assert "diverged" in err and "'d3'" in err and "|dq| = 46.04" in err
    assert "Traceback" not in err
    assert list(tmp_path.iterdir()) == []  # no result of a diverged run


def test_velocity_bound_is_ten_times_the_urdf_velocity_limit(ppp, urdf):
    limits = [joint.limit.velocity for joint in _moving(urdf)]
    assert envelope.velocity_bound(ppp).tolist() == [10.0 * v for v in limits]


@pytest.fixture(scope="module")
def short():
    return experiments.run("joint_pd_gravity", duration=0.05).sim


def test_a_joint_faster_than_its_bound_is_a_divergence_under_every_policy(ppp, short):
    bound = envelope.velocity_bound(ppp)
    for policy in ("stop", "record", "error"):
        settings = dataclasses.replace(short.settings, joint_limits=policy)
        dq = short.dq.copy()
        dq[30, 2] = bound[2] * (1 - 1e-9)
        envelope.check(ppp, dataclasses.replace(short, dq=dq, settings=settings))
        dq[30, 2] = -bound[2] * (1 + 1e-9)
        with pytest.raises(SimulationError, match=r"t = 0\.0300 s: joint 'd3' moves at"):
            envelope.check(ppp, dataclasses.replace(short, dq=dq, settings=settings))


def test_an_end_stop_excess_beyond_one_step_at_the_bound_is_a_divergence(ppp, short):
    tolerance = 10.0 * 2.0 * short.settings.dt  # velocity bound × dt, d2's URDF velocity 2 m/s
    upper = ppp.q_upper[1]

    def event(excess):
        return LimitEvent("d2", 0.012, upper + excess, upper, "upper")

    envelope.check(ppp, dataclasses.replace(short, limit_events=(event(0.99 * tolerance),)))
    with pytest.raises(SimulationError, match=r"t = 0\.0120 s: joint 'd2' reached"):
        envelope.check(ppp, dataclasses.replace(short, limit_events=(event(1.01 * tolerance),)))
    record = dataclasses.replace(short.settings, joint_limits="record")  # no stop hides it
    envelope.check(
        ppp, dataclasses.replace(short, settings=record, limit_events=(event(1.0),))
    )


def _penetration_limit_closed_form(urdf, torque_limit, stiffness, normal):
    """For the PPP (prismatic joints of constant direction): link k moves at Σ_(j ≤ k) a_j q̇_j,
    so B = Σ_k m_k A_kᵀ A_k, J_P = [a_1 a_2 a_3], |g_i| = |a_i · g| Σ_(k ≥ i) m_k."""
    joints = _moving(urdf)
    axes = []
    for joint in joints:
        rotation = urdf.get_transform(frame_to=joint.child)[:3, :3]
        axes.append(rotation @ np.asarray(joint.axis, dtype=float))
    masses = [urdf.link_map[joint.child].inertial.mass for joint in joints]
    n = len(joints)
    B = np.zeros((n, n))
    for k in range(n):
        A = np.zeros((3, n))
        A[:, : k + 1] = np.column_stack(axes[: k + 1])
        B += masses[k] * A.T @ A
    v = 10.0 * np.array([joint.limit.velocity for joint in joints])
    kinetic = 0.5 * v @ B @ v
    gravity = np.array([abs(a @ np.array([0, 0, 9.81])) * sum(masses[i:]) for i, a in
                        enumerate(axes)])
    lever = np.abs(np.column_stack(axes).T @ normal)
    pushing = lever > 1e-12
    force = np.min((torque_limit + gravity)[pushing] / lever[pushing])
    static = force / stiffness
    return static + math.sqrt(static**2 + 2 * kinetic / stiffness)


def test_a_penetration_deeper_than_the_energy_allows_is_a_divergence(ppp, urdf):
    sim = experiments.run("compliance_contact", duration=0.05).sim
    env = sim.environment
    normal = np.asarray(env.normal)
    row = 20
    limit = _penetration_limit_closed_form(urdf, sim.torque_limit, env.stiffness, normal)
    assert envelope.max_penetration(ppp, sim.q[row], env, sim.torque_limit) == pytest.approx(
        limit, rel=1e-9
    )

    def at_depth(depth):
        x = sim.x.copy()
        x[row] = np.asarray(env.rest_position) + depth * normal  # only the deepest row moves
        return dataclasses.replace(sim, x=x)

    envelope.check(ppp, at_depth(0.99 * limit))
    with pytest.raises(SimulationError, match=r"t = 0\.0200 s: the end effector is .* inside"):
        envelope.check(ppp, at_depth(1.01 * limit))


def _with_motion(sim, q):
    dq = np.gradient(q, sim.t, axis=0)
    return dataclasses.replace(sim, q=q, dq=dq)


def test_settled_by_its_rule_on_closed_form_motions():
    sim = experiments.run("joint_pd_gravity", duration=10.0).sim
    t = sim.t[:, None]
    decay = 0.1 * np.exp(-t / 0.5) * np.ones((1, 3))  # e^-18 of the excursion left at 9 s
    assert envelope.settled(_with_motion(sim, decay))
    sine = 0.1 * np.sin(2 * np.pi * t) * np.ones((1, 3))
    assert not envelope.settled(_with_motion(sim, sine))
    slow = 0.1 * np.exp(-t / 5.0) * np.ones((1, 3))  # e^-1.8 ≈ 17 % of the excursion left
    assert not envelope.settled(_with_motion(sim, slow))
    still = np.zeros_like(sim.q)
    assert envelope.settled(_with_motion(sim, still))
    broken = decay.copy()
    broken[-1, 0] = np.nan
    assert not envelope.settled(dataclasses.replace(sim, q=broken))


def test_metrics_say_settled_false_for_a_run_that_ends_moving():
    assert experiments.run("joint_pd_gravity").summary()["metrics"]["settled"] is True
    assert experiments.run("joint_pd_sine").summary()["metrics"]["settled"] is False
