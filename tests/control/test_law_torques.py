"""Every law of ppp_pin/control against its equation, written out here in numpy, and every
law's ``torque_derivatives`` (and the internal states' derivatives) against central finite
differences of the law itself.

Pinocchio gives only B(q), C(q, q̇), g(q), J_P(q) and x_e(q); J̇_P q̇ is a finite difference of
J_P along q̇. The robot is the rrp arm (revolute, revolute, prismatic: C ≠ 0, J_P varies with
q) with joint damping F added, so every term of each equation is at work.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from ppp_pin import analysis
from ppp_pin.control.adaptive import LinkRegressor, PinocchioRegressor, SlotineLi
from ppp_pin.control.interaction import Admittance, Compliance, ForceControl, Impedance
from ppp_pin.control.joint import JointInverseDynamics, JointPD
from ppp_pin.control.linear import NoClosedForm
from ppp_pin.control.operational import OperationalInverseDynamics, OperationalPD
from ppp_pin.control.redundancy import Redundancy
from ppp_pin.control.references import ForceReference, JointReference, TaskReference
from ppp_pin.environment import ElasticPlane
from ppp_pin.robot import load_robot
from ppp_pin.robots import builtin_robots
from ppp_pin.state import RobotState

LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
DAMPING = np.array([0.3, 0.2, 0.1])


@pytest.fixture(scope="module")
def rrp():
    builtin = builtin_robots()["rrp"]
    robot = load_robot(builtin.urdf_path(), ee_frame=builtin.ee_frame, cache=None)  # own copy
    robot.model.damping = DAMPING.copy()
    return robot


@pytest.fixture()
def rng():
    return np.random.default_rng(26)


# --- the plant's quantities, from Pinocchio only for B, C, g, J_P, x_e ------------------------


def B(robot, q):
    M = pin.crba(robot.model, robot.data, q)
    return np.triu(M) + np.triu(M, 1).T


def C(robot, q, dq):
    return np.array(pin.computeCoriolisMatrix(robot.model, robot.data, q, dq))


def g(robot, q):
    return np.array(pin.computeGeneralizedGravity(robot.model, robot.data, q))


def J(robot, q):
    J6 = pin.computeFrameJacobian(robot.model, robot.data, q, robot.ee_frame_id, LWA)
    return np.array(J6)[:3]


def x_e(robot, q):
    pin.framesForwardKinematics(robot.model, robot.data, q)
    return robot.data.oMf[robot.ee_frame_id].translation.copy()


def Jdot_dq(robot, q, dq, h=1e-6):
    """J̇_P q̇ = (d/ds J_P(q + s q̇)) q̇ by central differences."""
    return (J(robot, q + h * dq) - J(robot, q - h * dq)) / (2 * h) @ dq


def n(robot, q, dq):
    """n = C q̇ + F q̇ + g."""
    return C(robot, q, dq) @ dq + DAMPING * dq + g(robot, q)


def state_of(robot, rng, dq=True, h_e=None):
    q = rng.uniform(-0.6, 0.6, 3) + np.array([0.0, 0.4, 0.3])
    velocity = rng.uniform(-0.5, 0.5, 3) if dq else np.zeros(3)
    return RobotState(robot, q, velocity, h_e)


def task_reference(rng):
    return TaskReference(*(rng.uniform(-0.3, 0.3, 3) + np.array([0.3, 0.2, 0.4]) * k
                           for k in (1, 0, 0)))


# --- torques against their equations ----------------------------------------------------------


def test_joint_pd(rrp, rng):
    s = state_of(rrp, rng)
    Kp, Kd = np.diag([300.0, 200.0, 150.0]), np.diag([20.0, 15.0, 10.0])
    ref = JointReference(rng.uniform(-0.5, 0.5, 3))
    pd = Kp @ (ref.q - s.q) - Kd @ s.dq
    np.testing.assert_allclose(JointPD(model=rrp, Kp=Kp, Kd=Kd).torque(s, ref), g(rrp, s.q) + pd)
    law = JointPD(model=rrp, Kp=Kp, Kd=Kd, gravity_compensation=False)
    np.testing.assert_allclose(law.torque(s, ref), pd)


def test_joint_inverse_dynamics(rrp, rng):
    s = state_of(rrp, rng)
    Kp, Kd = np.diag([400.0, 300.0, 200.0]), np.diag([40.0, 30.0, 20.0])
    ref = JointReference(*rng.uniform(-0.5, 0.5, (3, 3)))
    y = ref.ddq + Kd @ (ref.dq - s.dq) + Kp @ (ref.q - s.q)
    expected = B(rrp, s.q) @ y + n(rrp, s.q, s.dq)
    law = JointInverseDynamics(model=rrp, Kp=Kp, Kd=Kd)
    np.testing.assert_allclose(law.torque(s, ref), expected, rtol=1e-12, atol=1e-12)


def test_slotine_li_with_the_link_regressor(rng):
    """τ = I q̈_r + F q̇_r + G sin q + K_D σ and θ̂̇ = Γ [q̈_r, q̇_r, sin q]ᵀ σ, any θ̂."""
    Lambda, KD, Gamma = 5.0, 8.0, np.diag([0.5, 0.2, 1.0])
    law = SlotineLi(regressor=LinkRegressor(), Lambda=Lambda, KD=KD, Gamma=Gamma)
    state = RobotState(builtin_robot("link1dof"), [0.4], [-0.3])  # the law reads q, q̇ only
    ref = JointReference([0.1], [0.2], [-0.5])
    theta = np.array([0.07, 0.4, 2.5])
    dq_r = ref.dq + Lambda * (ref.q - state.q)
    ddq_r = ref.ddq + Lambda * (ref.dq - state.dq)
    sigma = dq_r - state.dq
    tau, rate, got_sigma = law.torque(state, ref, theta)
    np.testing.assert_allclose(
        tau, theta[0] * ddq_r + theta[1] * dq_r + theta[2] * np.sin(state.q) + KD * sigma
    )
    Y = np.array([ddq_r[0], dq_r[0], np.sin(state.q[0])])
    np.testing.assert_allclose(rate, Gamma @ Y * sigma[0])
    np.testing.assert_allclose(got_sigma, sigma)


def test_slotine_li_with_pinocchio_regressor_at_the_true_parameters(rrp, rng):
    """Y θ = B q̈_r + C(q, q̇_r) q̇_r + g at θ = the robot's inertial parameters."""
    regressor = PinocchioRegressor(robot=rrp, columns=tuple(range(30)))
    law = SlotineLi(regressor=regressor, Lambda=4.0, KD=6.0, Gamma=0.1)
    s = state_of(rrp, rng)
    ref = JointReference(*rng.uniform(-0.5, 0.5, (3, 3)))
    dq_r = ref.dq + 4.0 * (ref.q - s.q)
    ddq_r = ref.ddq + 4.0 * (ref.dq - s.dq)
    expected = B(rrp, s.q) @ ddq_r + C(rrp, s.q, dq_r) @ dq_r + g(rrp, s.q) + 6.0 * (dq_r - s.dq)
    theta = regressor.true_parameters(rrp)
    np.testing.assert_allclose(law.torque(s, ref, theta).tau, expected, rtol=1e-10, atol=1e-10)


@pytest.mark.parametrize("cls", [OperationalPD, Compliance])
def test_operational_pd_and_compliance(rrp, rng, cls):
    s = state_of(rrp, rng)
    Kp, Kd = np.diag([500.0, 400.0, 300.0]), np.diag([30.0, 20.0, 10.0])
    ref = task_reference(rng)
    Jp = J(rrp, s.q)
    pd = Jp.T @ (Kp @ (ref.x - x_e(rrp, s.q)) - Kd @ Jp @ s.dq)
    np.testing.assert_allclose(cls(model=rrp, Kp=Kp, Kd=Kd).torque(s, ref), g(rrp, s.q) + pd)
    law = cls(model=rrp, Kp=Kp, Kd=Kd, gravity_compensation=False)
    np.testing.assert_allclose(law.torque(s, ref), pd, atol=1e-12)


def resolved(robot, s, a, contact):
    """B J_P⁻¹ (a − J̇_P q̇) + n [+ J_Pᵀ h_e]."""
    Jp = J(robot, s.q)
    tau = B(robot, s.q) @ np.linalg.solve(Jp, a - Jdot_dq(robot, s.q, s.dq)) + n(robot, s.q, s.dq)
    return tau + Jp.T @ s.h_e if contact else tau


def test_operational_inverse_dynamics(rrp, rng):
    s = state_of(rrp, rng)
    Kp, Kd = np.diag([400.0, 300.0, 200.0]), np.diag([40.0, 30.0, 20.0])
    ref = task_reference(rng)
    a = ref.ddx + Kd @ (ref.dx - J(rrp, s.q) @ s.dq) + Kp @ (ref.x - x_e(rrp, s.q))
    law = OperationalInverseDynamics(model=rrp, Kp=Kp, Kd=Kd)
    np.testing.assert_allclose(law.torque(s, ref), resolved(rrp, s, a, False), atol=1e-6)


def test_impedance(rrp, rng):
    s = state_of(rrp, rng, h_e=np.array([0.0, 3.0, -1.0]))
    Md, Kd, Kp = np.diag([2.0, 1.0, 1.5]), np.diag([60.0, 50.0, 40.0]), np.diag([500.0, 400, 300])
    ref = task_reference(rng)
    inner = Kd @ (ref.dx - J(rrp, s.q) @ s.dq) + Kp @ (ref.x - x_e(rrp, s.q)) - s.h_e
    a = np.linalg.solve(Md, Md @ ref.ddx + inner)
    law = Impedance(model=rrp, Md=Md, Kd=Kd, Kp=Kp)
    np.testing.assert_allclose(law.torque(s, ref), resolved(rrp, s, a, True), atol=1e-6)


def test_admittance_and_its_compliant_frame(rrp, rng):
    s = state_of(rrp, rng, h_e=np.array([1.0, 2.0, 0.0]))
    gains = {"Mt": np.diag([1.0, 2.0, 3.0]), "Kdt": 40.0, "Kpt": np.diag([300.0, 200, 100]),
             "Kp": np.diag([900.0, 800, 700]), "Kd": np.diag([60.0, 50, 40])}
    law = Admittance(model=rrp, **gains)
    frame = task_reference(rng)  # x_t, ẋ_t, ẍ_t
    a = frame.ddx + gains["Kd"] @ (frame.dx - J(rrp, s.q) @ s.dq) + gains["Kp"] @ (
        frame.x - x_e(rrp, s.q)
    )
    np.testing.assert_allclose(law.torque(s, frame), resolved(rrp, s, a, True), atol=1e-6)
    z, dz, h = rng.uniform(-0.1, 0.1, (3, 3))
    expected = np.linalg.solve(gains["Mt"], h - 40.0 * dz - gains["Kpt"] @ z)
    np.testing.assert_allclose(law.compliant_frame_acceleration(z, dz, h), expected)


@pytest.mark.parametrize("parallel", [False, True])
def test_force_control(rrp, rng, parallel):
    s = state_of(rrp, rng, h_e=np.array([0.0, 4.0, 0.0]))
    Md, Kd, Kp = np.diag([1.0, 2.0, 1.0]), np.diag([90.0, 80, 70]), np.diag([900.0, 800, 700])
    Kf, Ki = np.diag([0.01, 0.02, 0.03]), np.diag([0.1, 0.2, 0.3])
    law = ForceControl(model=rrp, Md=Md, Kd=Kd, Kp=Kp, Kf=Kf, Ki=Ki, parallel=parallel)
    f_d, x_F, x_d = rng.uniform(-0.2, 0.2, (3, 3)) + np.array([[0, 5, 0], [0.2, 0.2, 0.3],
                                                               [0.1, 0, 0]])
    ref = ForceReference(f_d, x_F, x_d if parallel else None)
    target = x_F + x_d if parallel else x_F
    a = np.linalg.solve(Md, -Kd @ J(rrp, s.q) @ s.dq + Kp @ (target - x_e(rrp, s.q)))
    np.testing.assert_allclose(law.torque(s, ref), resolved(rrp, s, a, True), atol=1e-6)
    error = law.force_error(f_d, s.h_e)
    np.testing.assert_allclose(error, f_d - s.h_e)
    x_I = np.array([0.01, -0.02, 0.03])
    np.testing.assert_allclose(law.position_reference(error, x_I), Kf @ (f_d - s.h_e) + x_I)
    np.testing.assert_allclose(law.integral_rate(error), Ki @ (f_d - s.h_e))


def test_redundancy_inverse_and_null_space_on_a_redundant_task():
    """J# = B⁻¹Jᵀ(J B⁻¹ Jᵀ + δ² I)⁻¹, δ² = μ0 (1 − μ_min/μ0)² below μ0, and the null-space
    torque (I − Jᵀ J#ᵀ) τ0, τ0 = −K (q − q_p) − D q̇, on the UR5's position task (m = 3 < 6)."""
    robot = builtin_robot("ur5")
    q = np.array([0.3, -1.2, 1.4, -1.6, -1.4, 0.4])
    dq = np.linspace(-0.2, 0.3, 6)
    Jp, M = J(robot, q), B(robot, q)
    lam_inv = Jp @ np.linalg.solve(M, Jp.T)
    mu_min = np.linalg.eigvalsh(lam_inv).min()
    posture = np.zeros(6)
    for mu_0 in (0.0, 4.0 * mu_min):
        redundancy = Redundancy(singular_threshold=mu_0, q_posture=posture, K_null=5.0, D_null=1.0)
        delta2 = mu_0 * (1 - mu_min / mu_0) ** 2 if mu_min < mu_0 else 0.0
        J_sharp = np.linalg.solve(M, Jp.T) @ np.linalg.inv(lam_inv + delta2 * np.eye(3))
        inverse = redundancy.inverse(Jp, M)
        np.testing.assert_allclose(inverse.J_sharp, J_sharp, rtol=1e-9)
        assert inverse.damping == pytest.approx(delta2, abs=1e-15)
        tau_0 = -5.0 * (q - posture) - 1.0 * dq
        np.testing.assert_allclose(
            redundancy.null_space_torque(Jp, inverse, q, dq), tau_0 - Jp.T @ J_sharp.T @ tau_0
        )
    law = OperationalPD(model=robot, Kp=200.0, Kd=20.0, null_space=redundancy)
    x_d = x_e(robot, q) + np.array([0.01, -0.02, 0.03])
    expected = g(robot, q) + Jp.T @ (200.0 * (x_d - x_e(robot, q)) - 20.0 * Jp @ dq)
    expected += tau_0 - Jp.T @ redundancy.inverse(Jp, M).J_sharp.T @ tau_0
    got = law.torque(RobotState(robot, q, dq), TaskReference(x_d))
    np.testing.assert_allclose(got, expected, atol=1e-9)


def builtin_robot(name):
    from ppp_pin.robots import resolve_robot

    return resolve_robot(name)


# --- derivatives against finite differences ---------------------------------------------------


def fd(function, x):
    """∂function/∂x by central differences (step 1e-6 max(1, |x_i|))."""
    return analysis.numerical_jacobian(function, np.asarray(x, float))


def check_derivatives(law, s, ref, *extra, atol=1e-6):
    """Each field of ``law.torque_derivatives`` against central differences of its torque."""
    robot = s.robot

    def tau(q=s.q, dq=s.dq, h_e=s.h_e, reference=ref):
        out = law.torque(RobotState(robot, q, dq, h_e), reference, *extra)
        return np.asarray(out[0] if extra else out)

    got = law.torque_derivatives(s, ref, *extra)
    scale = max(1.0, float(np.abs(got.q).max()))
    np.testing.assert_allclose(got.q, fd(lambda q: tau(q=q), s.q), atol=atol * scale)
    np.testing.assert_allclose(got.dq, fd(lambda v: tau(dq=v), s.dq), atol=atol * scale)
    np.testing.assert_allclose(got.h_e, fd(lambda h: tau(h_e=h), s.h_e), atol=atol * scale)
    assert len(got.reference) == len(ref)
    for i, part in enumerate(got.reference):
        if ref[i] is None:
            assert part is None
            continue

        def moved(value, i=i):
            return tau(reference=ref._replace(**{ref._fields[i]: value}))

        np.testing.assert_allclose(part, fd(moved, ref[i]), atol=atol * scale)


def test_joint_law_derivatives_at_any_state(rrp, rng):
    Kp, Kd = np.diag([300.0, 200.0, 150.0]), np.diag([20.0, 15.0, 10.0])
    s = state_of(rrp, rng)
    ref = JointReference(*rng.uniform(-0.5, 0.5, (3, 3)))
    for law in (
        JointPD(model=rrp, Kp=Kp, Kd=Kd),
        JointPD(model=rrp, Kp=Kp, Kd=Kd, gravity_compensation=False),
        JointInverseDynamics(model=rrp, Kp=Kp, Kd=Kd),
    ):
        check_derivatives(law, s, ref)


def test_adaptive_law_derivatives(rrp, rng):
    regressor = PinocchioRegressor(robot=rrp, columns=tuple(range(30)))
    law = SlotineLi(regressor=regressor, Lambda=np.diag([4.0, 3.0, 2.0]), KD=6.0, Gamma=0.1)
    s = state_of(rrp, rng)
    ref = JointReference(*rng.uniform(-0.5, 0.5, (3, 3)))
    check_derivatives(law, s, ref, regressor.true_parameters(rrp))
    with pytest.raises(NoClosedForm, match="theta_hat = theta"):
        law.torque_derivatives(s, ref, 1.1 * regressor.true_parameters(rrp))
    link = SlotineLi(regressor=LinkRegressor(), Lambda=5.0, KD=8.0, Gamma=1.0)
    one = RobotState(builtin_robot("link1dof"), [0.4], [-0.3])
    check_derivatives(link, one, JointReference([0.1], [0.2], [-0.5]), np.array([0.07, 0.4, 2.5]))


def test_task_law_derivatives_at_rest_in_contact(rrp, rng):
    """At q̇ = 0 (where the task laws' closed form holds), with a measured force."""
    s = state_of(rrp, rng, dq=False, h_e=np.array([0.5, 3.0, -1.0]))
    gains = {"Kp": np.diag([500.0, 400, 300]), "Kd": np.diag([50.0, 40, 30])}
    task = task_reference(rng)
    force = ForceReference([0.0, 5.0, 0.0], [0.2, 0.25, 0.3], [0.05, 0.0, 0.0])
    cases = [
        (OperationalPD(model=rrp, **gains), task),
        (OperationalPD(model=rrp, **gains, gravity_compensation=False), task),
        (Compliance(model=rrp, **gains), task),
        (OperationalInverseDynamics(model=rrp, **gains), task),
        (Impedance(model=rrp, Md=np.diag([2.0, 1, 1.5]), **gains), task),
        (Admittance(model=rrp, Mt=1.0, Kdt=40.0, Kpt=300.0, **gains), task),
        (ForceControl(model=rrp, Md=1.5, Kf=0.01, Ki=0.2, **gains), force._replace(x=None)),
        (ForceControl(model=rrp, Md=1.5, Kf=0.01, Ki=0.2, parallel=True, **gains), force),
    ]
    for law, ref in cases:
        check_derivatives(law, s, ref)


def test_no_closed_form_where_the_laws_have_none(rrp, rng):
    moving = state_of(rrp, rng)
    law = OperationalInverseDynamics(model=rrp, Kp=100.0, Kd=10.0)
    with pytest.raises(NoClosedForm, match="q̇ = 0"):
        law.torque_derivatives(moving, task_reference(rng))
    at_rest = RobotState(rrp, moving.q)
    redundant = OperationalInverseDynamics(
        model=rrp, Kp=100.0, Kd=10.0, redundancy=Redundancy(singular_threshold=1e-3)
    )
    with pytest.raises(NoClosedForm, match="position task without redundancy"):
        redundant.torque_derivatives(at_rest, task_reference(rng))
    ur5 = builtin_robot("ur5")
    pose = OperationalPD(model=ur5, Kp=100.0, Kd=10.0, task="pose")
    with pytest.raises(NoClosedForm, match="position task"):
        pose.torque_derivatives(RobotState(ur5, np.full(6, 0.3)), TaskReference(np.zeros(6)))


def test_internal_states_derivatives(rrp, rng):
    """The compliant frame's and the force integrator's reference and rate against central
    differences in their states c and the measured h_A."""
    environment = ElasticPlane(stiffness=2000.0, normal=(0.0, 1.0, 0.0), rest_position=(0, 0.2, 0))
    admittance = Admittance(model=rrp, Mt=np.diag([1.0, 2, 3]), Kdt=40.0, Kpt=300.0, Kp=900.0,
                            Kd=60.0)
    force = ForceControl(model=rrp, Md=1.0, Kd=90.0, Kp=900.0, Kf=0.01, Ki=np.diag([0.1, 0.2, 0.3]),
                         parallel=True)
    q = np.array([0.1, 0.5, 0.3])
    loops = [
        analysis.ClosedLoop(rrp, admittance, np.array([0.3, 0.2, 0.4]), q, environment),
        analysis.ClosedLoop(rrp, force, np.array([0.05, 0.0, 0.0]), q, environment,
                            f_d=np.array([0.0, 4.0, 0.0]), x_I0=np.array([0.2, 0.25, 0.3])),
    ]
    for loop in loops:
        c = rng.uniform(-0.1, 0.1, loop.states.size)
        check_states(loop.states, c, np.array([0.3, 4.0, -0.2]))


def check_states(states, c, h):
    got = states.derivatives()
    for i, (r_c, r_h) in enumerate(zip(got.reference_c, got.reference_h)):
        np.testing.assert_allclose(r_c, fd(lambda x, i=i: states.reference(h, x)[i], c), atol=1e-7)
        np.testing.assert_allclose(r_h, fd(lambda y, i=i: states.reference(y, c)[i], h), atol=1e-7)
    np.testing.assert_allclose(got.rate_c, fd(lambda x: states.rate(h, x), c), atol=1e-7)
    np.testing.assert_allclose(got.rate_h, fd(lambda y: states.rate(y, c), h), atol=1e-7)


def test_a_law_of_ones_own_is_analysed_by_finite_differences(rrp):
    """A user's PD with gravity compensation (a class with ``torque`` only) gets the loop's
    Jacobian by finite differences, and it is JointPD's analytical one."""
    Kp, Kd = np.diag([300.0, 200.0, 150.0]), np.diag([20.0, 15.0, 10.0])

    class MyPD:
        def torque(self, state, reference):
            return state.g + Kp @ (reference.q - state.q) - Kd @ state.dq

    q_d, q0 = np.array([0.2, 0.6, 0.25]), np.array([0.0, 0.4, 0.2])
    own = analysis.analyze_loop(analysis.ClosedLoop(rrp, MyPD(), q_d, q0))
    law = JointPD(model=rrp, Kp=Kp, Kd=Kd)
    ours = analysis.analyze_loop(analysis.ClosedLoop(rrp, law, q_d, q0))
    assert own.jacobian_check == {
        "analytical": False, "reason": "finite differences only: MyPD has no torque_derivatives"
    }
    assert ours.jacobian_check["analytical"]
    np.testing.assert_allclose(own.equilibrium["q"], q_d, atol=1e-10)
    np.testing.assert_allclose(own.A, ours.A, atol=1e-5 * np.abs(ours.A).max())
    np.testing.assert_allclose(np.sort_complex(own.eigenvalues), np.sort_complex(ours.eigenvalues),
                               rtol=1e-5)


# --- the laws' equilibria and error dynamics --------------------------------------------------


def test_equilibria_of_the_laws_against_their_closed_forms(rrp):
    """Each law's ``equilibrium(loop)`` against the rest condition written out here: the PD
    without g sags by K_p⁻¹ g(q_d); springs in series along the plane's normal n = y,
    x_e,y = (K_P x_d,y + K x_r,y)/(K_P + K); force control n·x_e = n·x_r + n·f_d / K."""
    from types import SimpleNamespace

    plane = ElasticPlane(stiffness=2000.0, normal=(0.0, 1.0, 0.0), rest_position=(0, 0.2, 0))
    q_d = np.array([0.2, 0.6, 0.25])
    loop = SimpleNamespace(robot=rrp, set_point=q_d, environment=None, q_start=q_d)
    sag = JointPD(model=rrp, Kp=400.0, Kd=20.0, gravity_compensation=False).equilibrium(loop)[0]
    np.testing.assert_allclose(sag, q_d - g(rrp, q_d) / 400.0)
    np.testing.assert_array_equal(JointPD(model=rrp, Kp=400.0, Kd=20.0).equilibrium(loop)[0], q_d)
    x_d = np.array([0.3, 0.25, 0.4])  # 5 cm into the plane
    loop = SimpleNamespace(robot=rrp, set_point=x_d, environment=plane, q_start=q_d)
    K_P = np.diag([300.0, 500.0, 700.0])
    for law, k in (
        (Compliance(model=rrp, Kp=K_P, Kd=10.0), 500.0),
        (Impedance(model=rrp, Md=1.0, Kd=10.0, Kp=K_P), 500.0),
        (Admittance(model=rrp, Mt=1.0, Kdt=10.0, Kpt=800.0, Kp=K_P, Kd=10.0), 800.0),
    ):
        x_star, rule = law.equilibrium(loop)
        assert "K_P (x_d - x_e)" in rule
        np.testing.assert_allclose(x_star, [0.3, (k * 0.25 + 2000.0 * 0.2) / (k + 2000.0), 0.4])
    force = ForceControl(model=rrp, Md=1.0, Kd=10.0, Kp=100.0, Kf=0.01, Ki=0.1, parallel=True)
    loop.f_d, loop.x_I0 = np.array([0.0, 6.0, 0.0]), np.array([0.01, 0.02, 0.03])
    x_star = force.equilibrium(loop)[0]
    np.testing.assert_allclose(x_star, [0.31, 0.2 + 6.0 / 2000.0, 0.43])
    mismatch = JointInverseDynamics(model=builtin_robot("rrp"), Kp=100.0, Kd=20.0)
    assert mismatch.equilibrium(SimpleNamespace(robot=rrp, set_point=q_d))[1].endswith(
        "(model mismatch)"
    )  # another Robot object: its model is not the plant's


def test_error_dynamics_are_the_laws_gains():
    robot = builtin_robot("rrp")
    Kp, Kd = np.diag([100.0, 200.0, 300.0]), np.diag([20.0, 30.0, 40.0])
    for law, stiffness, damping in (
        (JointInverseDynamics(model=robot, Kp=Kp, Kd=Kd), Kp, Kd),
        (OperationalInverseDynamics(model=robot, Kp=Kp, Kd=Kd), Kp, Kd),
        (Impedance(model=robot, Md=2.0, Kd=Kd, Kp=Kp), Kp / 2.0, Kd / 2.0),
    ):
        got_Kp, got_Kd, equation = law.error_dynamics()
        np.testing.assert_allclose(got_Kp, stiffness)
        np.testing.assert_allclose(got_Kd, damping)
        assert "e''" in equation
    assert not hasattr(JointPD(model=robot, Kp=Kp, Kd=Kd), "error_dynamics")
