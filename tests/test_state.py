"""The robot state: its members against independent references, its pass-order independence,
its caching, another model at the same instant, and its checks at the boundary."""

from __future__ import annotations

import doctest

import numpy as np
import pinocchio as pin
import pytest

import ppp_pin
from ppp_pin import experiments, kinematics, state
from ppp_pin.environment import ElasticPlane
from ppp_pin.errors import DimensionError, InvalidArgumentError, NonFiniteError
from ppp_pin.experiments.arms import load_arm
from ppp_pin.state import RobotState

LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
UR5_Q = np.array([0.3, -1.2, 1.4, -1.8, -1.5, 0.4])


@pytest.fixture(scope="module")
def ppp() -> ppp_pin.Robot:
    return ppp_pin.load_robot()


@pytest.fixture(scope="module")
def ur5() -> ppp_pin.Robot:
    return load_arm("ur5")


def _random_state(robot: ppp_pin.Robot, seed: int) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    low, high = np.maximum(robot.q_lower, -2.0), np.minimum(robot.q_upper, 2.0)
    return rng.uniform(low, high), rng.normal(size=robot.nv)


def test_module_example_holds():
    failures, tried = doctest.testmod(state, verbose=False)
    assert tried > 0 and failures == 0


def test_position_is_the_dh_chain_of_the_report(ppp):
    rng = np.random.default_rng(0)
    for _ in range(10):
        q = rng.uniform(ppp.q_lower, ppp.q_upper)
        expected = kinematics.dh_chain(q)["B_T_E"]
        np.testing.assert_allclose(RobotState(ppp, q).T_base_ee, expected, atol=1e-12)
        np.testing.assert_allclose(RobotState(ppp, q).position, expected[:3, 3], atol=1e-12)


@pytest.mark.parametrize("task", ["position", "pose"])
def test_task_jacobian_and_bias_are_the_derivatives_of_the_task_pose(ur5, task):
    """ẋ = J_A q̇ and ẍ = J_A q̈ + J̇_A q̇, by central differences of x_e(q(t)) along
    q(t) = q + q̇ t + ½ q̈ t² (pose angles compared through the wrapped task error)."""
    from ppp_pin.control.task import task_error

    q, dq = UR5_Q, np.random.default_rng(1).normal(size=6)
    ddq = np.random.default_rng(2).normal(size=6)
    at = RobotState(ur5, q, dq)
    h = 1e-5

    def x(t: float) -> np.ndarray:
        return RobotState(ur5, q + dq * t + 0.5 * ddq * t * t).task_pose(task)

    velocity = task_error(x(h), x(-h), task) / (2 * h)
    acceleration = (task_error(x(h), x(0.0), task) - task_error(x(0.0), x(-h), task)) / h**2
    np.testing.assert_allclose(at.task_jacobian(task) @ dq, velocity, atol=1e-7)
    expected = at.task_jacobian(task) @ ddq + at.task_bias(task)
    np.testing.assert_allclose(expected, acceleration, atol=2e-4)


def test_dynamics_members_against_crba_and_rnea(ur5):
    """B, g, n, required_torque and forward_dynamics agree with each other as the equations of
    motion say: B q̈ + n = τ, ABA inverts it, g = rnea(q, 0, 0)."""
    q, dq = _random_state(ur5, 3)
    s = RobotState(ur5, q, dq)
    ddq = np.random.default_rng(4).normal(size=6)
    np.testing.assert_allclose(s.B, s.B.T, atol=0)
    np.testing.assert_allclose(s.g, pin.rnea(ur5.model, ur5.data, q, 0 * dq, 0 * dq), atol=1e-12)
    tau = s.required_torque(ddq)
    np.testing.assert_allclose(tau, s.B @ ddq + s.n, atol=1e-9)
    np.testing.assert_allclose(s.forward_dynamics(tau), ddq, atol=1e-9)
    np.testing.assert_allclose(s.rnea(ddq), s.B @ ddq + s.C @ dq + s.g, atol=1e-9)


def test_contact_torque_balances_the_measured_force(ppp):
    q, dq = np.array([0.05, -0.02, 0.1]), np.zeros(3)
    h_e = np.array([1.0, -2.0, 3.0])
    s = RobotState(ppp, q, dq, h_e)
    np.testing.assert_allclose(s.contact_torque, s.J_P.T @ h_e, atol=0)
    assert s.in_contact and not RobotState(ppp, q, dq).in_contact
    # The contact force enters the plant: B q̈ + n = τ − J_Pᵀ h_e.
    tau = np.array([1.0, 50.0, -1.0])
    np.testing.assert_allclose(s.B @ s.forward_dynamics(tau) + s.n, tau - s.J_P.T @ h_e)


def test_members_do_not_depend_on_the_order_of_passes(ur5):
    """Two states of one robot, their members asked in interleaved orders, equal the members of
    fresh states asked one at a time: no member reads another pass's leftovers in data."""
    (qa, dqa), (qb, dqb) = _random_state(ur5, 5), _random_state(ur5, 6)
    names = ("J_base", "position", "dJ_dq", "T_base_ee", "B", "g", "n", "J_dot")

    def fresh(q, dq, name):
        return np.array(getattr(RobotState(ur5, q, dq), name))

    a, b = RobotState(ur5, qa, dqa), RobotState(ur5, qb, dqb)
    for name in names:  # interleave: a's pass, then b's, then read a's next member
        got_a, got_b = np.array(getattr(a, name)), np.array(getattr(b, name))
        np.testing.assert_array_equal(got_a, fresh(qa, dqa, name), err_msg=name)
        np.testing.assert_array_equal(got_b, fresh(qb, dqb, name), err_msg=name)
    for task in ("position", "pose"):
        np.testing.assert_array_equal(
            a.task_bias(task), RobotState(ur5, qa, dqa).task_bias(task), err_msg=task
        )


def test_position_with_the_jacobian_pass_ignores_other_states_passes(ur5):
    """Once a state has given J, its position comes with the Jacobian pass; another state's
    passes on the shared data in between change nothing: x_e is the forward kinematics of
    its own q (Pinocchio's frame placement from a fresh data)."""
    (qa, dqa), (qb, dqb) = _random_state(ur5, 7), _random_state(ur5, 8)
    a, b = RobotState(ur5, qa, dqa), RobotState(ur5, qb, dqb)
    a.J_base  # noqa: B018  (a task-space law asks for J: later positions use its pass)
    for q, dq in ((qb, dqb), (qa, dqa)):
        a.update(q, dq)
        b.J_base, b.position, b.B  # noqa: B018  (b's passes overwrite the shared data)
        data = ur5.model.createData()
        pin.framesForwardKinematics(ur5.model, data, a.q)
        np.testing.assert_array_equal(a.position, data.oMf[ur5.ee_frame_id].translation)
        J = pin.computeFrameJacobian(ur5.model, data, a.q, ur5.ee_frame_id, LWA)
        np.testing.assert_array_equal(a.J_base, J)


def test_the_contact_force_is_the_spring_along_the_normal():
    """h_e = K n·(x − x_r) n inside the plane, None outside, for an oblique normal; a
    non-finite or wrongly shaped x is refused by name."""
    normal = np.array([0.3, -0.5, 0.8]) / np.linalg.norm([0.3, -0.5, 0.8])
    plane = ElasticPlane(stiffness=2500.0, normal=tuple(normal), rest_position=(0.1, 0.2, 0.3))
    rng = np.random.default_rng(3)
    for _ in range(20):
        x = rng.uniform(-1.0, 1.0, 3)
        depth = float(normal @ (x - np.array([0.1, 0.2, 0.3])))
        force = plane.contact_force(x)
        if depth <= 0:
            assert force is None
        else:
            np.testing.assert_allclose(force, 2500.0 * depth * normal, rtol=1e-12, atol=1e-12)
    with pytest.raises(NonFiniteError, match="x must be finite"):
        plane.contact_force(np.array([np.nan, 0.0, 0.0]))
    with pytest.raises(NonFiniteError, match="x must be finite"):
        plane.contact_force([0.0, np.inf, 0.0])
    with pytest.raises(DimensionError, match=r"x must have shape \(3,\)"):
        plane.contact_force([0.0, 1.0])


def test_update_forgets_every_member(ppp):
    s = RobotState(ppp, [0.0, 0.0, 0.0])
    first = s.position.copy()
    s.update([0.1, 0.0, 0.0])
    np.testing.assert_allclose(s.position - first, [0.1, 0.0, 0.0], atol=1e-12)
    assert s.position is s.position  # kept until the next update


def test_another_model_at_the_same_instant(ppp):
    """A law's model with other masses: same q, q̇, h_e and kinematics, its own dynamics."""
    scaled = experiments.joint.scaled_masses(ppp, 0.5)
    s = RobotState(ppp, [0.0, 0.05, 0.0], [0.1, 0.0, 0.0], [0.0, 1.0, 0.0])
    other = s.of(scaled)
    assert s.of(ppp) is s and s.of(scaled) is other
    np.testing.assert_array_equal(other.q, s.q)
    np.testing.assert_allclose(other.position, s.position)
    np.testing.assert_allclose(other.g, 0.5 * s.g, rtol=1e-12)
    s.update([0.1, 0.05, 0.0])
    np.testing.assert_array_equal(s.of(scaled).q, [0.1, 0.05, 0.0])
    np.testing.assert_array_equal(s.of(scaled).h_e, [0.0, 0.0, 0.0])
    link = ppp_pin.load_robot(ppp_pin.robot.urdf_path("link1dof"))
    with pytest.raises(InvalidArgumentError, match="cannot share the state"):
        s.of(link)


def test_the_boundary_checks_name_what_is_wrong(ppp):
    with pytest.raises(DimensionError, match=r"^q must have shape \(3,\)"):
        RobotState(ppp, [0.0, 0.0])
    with pytest.raises(NonFiniteError, match=r"^dq must be finite"):
        RobotState(ppp, [0.0] * 3, [np.nan, 0.0, 0.0])
    with pytest.raises(DimensionError, match=r"^h_e must have shape \(3,\)"):
        RobotState(ppp, [0.0] * 3).set_force([1.0, 2.0])
    with pytest.raises(InvalidArgumentError, match="task must be one of"):
        RobotState(ppp, [0.0] * 3).task_jacobian("orientation")
    with pytest.raises(InvalidArgumentError, match="zyz_branch"):
        RobotState(ppp, [0.0] * 3, zyz_branch=0)


def test_one_dof_robot_members_keep_their_shapes():
    link = ppp_pin.load_robot(ppp_pin.robot.urdf_path("link1dof"))
    s = RobotState(link, [0.3], [0.1])
    assert s.J_base.shape == (6, 1) and s.J_P.shape == (3, 1) and s.J_dot.shape == (6, 1)
    assert s.B.shape == (1, 1) and s.g.shape == (1,) and s.task_jacobian("pose").shape == (6, 1)
