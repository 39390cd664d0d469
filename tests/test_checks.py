"""The one verification pipeline: which robot is the report's PPP, the claims every
experiment declares, and the run claims where the two former paths disagreed, on rest states
solved here (Newton's method on the rest equation written out in the test) on robots whose
gravity torque depends on q."""

from __future__ import annotations

import dataclasses
from types import SimpleNamespace

import numpy as np
import pinocchio as pin
import pytest

from ppp_pin import experiments
from ppp_pin.checks import CLAIMS, experiment_checks, printed
from ppp_pin.robots import resolve_robot


def test_every_experiment_declares_known_claims():
    declared = {name: experiments.get(name).claims for name in experiments.names()}
    assert {claim for claims in declared.values() for claim in claims} <= set(CLAIMS)
    assert declared["joint_pd_gravity"] == ("rest",)
    assert declared["force_control"] == ("force",)


@pytest.mark.parametrize(("spec", "expected"), [
    ("ppp", True), ("urdf/ppp.toml", True), ("rrp", False), ("rpr", False), ("link1dof", False),
])  # fmt: skip
def test_the_report_ppp_is_recognised_by_its_model(spec, expected):
    assert printed.applies(resolve_robot(spec)) is expected


def test_a_ppp_with_another_mass_is_not_the_report_ppp():
    robot = resolve_robot("ppp")
    inertia = robot.model.inertias[2]
    robot.model.inertias[2] = pin.Inertia(inertia.mass * 1.01, inertia.lever, inertia.inertia)
    assert not printed.applies(robot)


def _gravity(robot, q):
    return np.asarray(pin.computeGeneralizedGravity(robot.model, robot.model.createData(), q))


def _mass(robot, q):
    B = pin.crba(robot.model, robot.model.createData(), q)
    return np.triu(B) + np.triu(B, 1).T


def _newton(residual, q0):
    """A root of ``residual`` by Newton's method, central-difference Jacobian."""
    q = np.array(q0, dtype=float)
    for _ in range(50):
        r = residual(q)
        J = np.column_stack([(residual(q + 1e-7 * e) - residual(q - 1e-7 * e)) / 2e-7
                             for e in np.eye(len(q))])  # fmt: skip
        q = q - np.linalg.solve(J, r)
        if np.abs(r).max() < 1e-13:
            break
    return q


def _at_rest(robot, name, q, config, controller, signals, model_mismatch=None):
    """A run of ``name`` on ``robot`` whose log rests at ``q`` for 1 s (1 ms steps)."""
    n = 1001
    t = np.linspace(0.0, 1.0, n)
    data = robot.model.createData()
    pin.framesForwardKinematics(robot.model, data, q)
    x = data.oMf[robot.ee_frame_id].translation
    g = _gravity(robot, q)
    sim = SimpleNamespace(
        t=t, q=np.tile(q, (n, 1)), dq=np.zeros((n, robot.nv)), tau=np.tile(g, (n, 1)),
        x=np.tile(x, (n, 1)), h_e=np.zeros((n, 3)), limit_events=(), environment=None,
        signals={key: np.tile(value, (n, 1)) for key, value in signals.items()},
        settings=SimpleNamespace(dt=1e-3, integrator="euler"),
    )  # fmt: skip
    spec = dataclasses.replace(experiments.get(name))
    return SimpleNamespace(
        spec=spec, name=name, sim=sim, config=config, controller=controller,
        model_mismatch=model_mismatch, setup=None, robot=robot.name,
        robot_load={"urdf": str(robot.urdf), "ee_frame": robot.ee_frame},
    )  # fmt: skip


def test_the_pd_without_gravity_rests_where_g_is_taken_at_the_rest():
    """Kp (q_d − q*) = g(q*): the check takes g at q*; the PPP's former rule
    q* = q_d − Kp⁻¹ g(q_d) (g at q_d, exact only where g is constant) misses the rest."""
    robot = resolve_robot("rpr")
    q_d = np.array([0.3, 0.2, 0.6])
    Kp = np.diag([40.0, 400.0, 20.0])
    q_rest = _newton(lambda q: Kp @ (q_d - q) - _gravity(robot, q), q_d)
    config = SimpleNamespace(q_d=tuple(q_d), gravity_compensation=False)
    run = _at_rest(robot, "joint_pd_no_gravity", q_rest, config, {"Kp": Kp}, {"q_d": q_d})
    rest = [c for c in experiment_checks({"run": run}) if c.id == "6/joint_pd_no_gravity"]
    assert rest[0].status == "pass" and rest[0].deviation < 1e-9
    former = q_d - np.linalg.solve(Kp, _gravity(robot, q_d))
    assert np.abs(former - q_rest).max() > 10 * rest[0].tolerance


def test_the_mismatch_error_is_taken_at_the_final_q():
    """At rest B̂(q) Kp e + ĝ(q) = g(q), B̂ = s B, ĝ = s g at the final q; the PPP's former
    rule took B and g at q_d. (On the rpr robot gravity is an acceleration of its vertical
    lift, B⁻¹ g constant, and the two agree: the UR5's do not.)"""
    robot = resolve_robot("ur5")
    q_d = np.array([0.3, -1.2, 1.0, -0.5, 0.4, 0.2])
    Kp, s = np.diag([100.0, 50.0, 50.0, 100.0, 100.0, 100.0]), 0.8

    def residual(q):
        return s * _mass(robot, q) @ Kp @ (q_d - q) + s * _gravity(robot, q) - _gravity(robot, q)

    q_rest = _newton(residual, q_d)
    run = _at_rest(robot, "joint_inverse_dynamics_mismatch", q_rest, SimpleNamespace(),
                   {"Kp": Kp}, {"q_d": q_d}, {"mass_scale": s})  # fmt: skip
    check = next(c for c in experiment_checks({"run": run}) if c.id.startswith("7/"))
    assert check.status == "pass" and check.deviation < 1e-9
    former = np.linalg.solve(s * _mass(robot, q_d) @ Kp, (1 - s) * _gravity(robot, q_d))
    assert np.abs(former - (q_d - q_rest)).max() > 10 * check.tolerance


def test_a_run_off_its_rest_fails():
    robot = resolve_robot("rpr")
    q_d = np.array([0.3, 0.2, 0.6])
    config = SimpleNamespace(q_d=tuple(q_d), gravity_compensation=True)
    run = _at_rest(robot, "joint_pd_gravity", q_d + 1e-3, config, {"Kp": np.eye(3)},
                   {"q_d": q_d})  # fmt: skip
    by_id = {c.id: c for c in experiment_checks({"run": run})}
    assert by_id["6/joint_pd_gravity"].status == "fail"
    assert by_id["6/joint_pd_gravity"].deviation == pytest.approx(1e-3)
    assert by_id["eom/joint_pd_gravity"].status == "pass"  # tau = g holds the rest


def test_parallel_force_position_reaches_x_d_across_an_oblique_wall():
    """§15 at rest: x_e = x_d + x_F with x_F along n, so (I − n nᵀ)(x_e − x_d) = 0; the PPP's
    former rule (the components where |n_i| < 0.5) reads an oblique wall's x_F as an error."""
    from ppp_pin.environment import ElasticPlane

    robot = resolve_robot("rrp")
    wall = ElasticPlane(300.0, (-0.926, 0.357, -0.124), (0.34, 0.48, 0.23))
    n, f_d = wall.n, 2.0
    x_d = np.array([0.45, 0.43, 0.25])
    x_F = (f_d / wall.stiffness - n @ (x_d - wall.rest_position)) * n  # K n^T (x_e - x_r) = f_d
    x_e = x_d + x_F
    run = _at_rest(robot, "parallel_force_position", np.array([0.5, 0.9, 0.16]),
                   SimpleNamespace(), {}, {"f_d": f_d * n, "x_d": x_d, "x_F": x_F})  # fmt: skip
    run.sim.x[:], run.sim.h_e[:], run.sim.environment = x_e, f_d * n, wall
    by_id = {c.id: c for c in experiment_checks({"run": run})}
    for row in ("identity", "force", "position"):
        assert by_id[f"15/parallel_force_position/{row}"].status == "pass", row
    former = np.abs((x_e - x_d)[np.abs(n) < 0.5]).max()
    assert former > 50 * by_id["15/parallel_force_position/position"].tolerance
