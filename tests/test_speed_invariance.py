"""The tuned paths give the same numbers as the straightforward ones (issue 7; no timing here).

- The simulator against a plain step-by-step loop written here (semi-implicit Euler with
  Pinocchio's ABA, saturation, logging, per-step limit recording): identical arrays.
- Its optional fast protocol (``command`` + ``signals_at``) against the per-sample protocol
  of the same controller: identical arrays, signals included.
- The unvalidated kernels (``dynamics._Terms``, the laws' ``_torque``, the LAPACK solve,
  vectorised trajectory sampling) against the public, validated functions at seeded random
  states: identical bytes (values and signs of zero).
"""

from __future__ import annotations

import os

import numpy as np
import pinocchio as pin
import pytest

from ppp_pin import dynamics, load_robot
from ppp_pin.control.adaptive import AdaptiveTracking, PinocchioRegressor, SlotineLi
from ppp_pin.control.interaction import (
    Admittance,
    AdmittanceController,
    ForceControl,
    ForceController,
    Impedance,
)
from ppp_pin.control.joint import JointInverseDynamics, JointPD, JointTracking
from ppp_pin.control.operational import (
    OperationalInverseDynamics,
    OperationalPD,
    TaskTracking,
    _solve,
    task_pose,
)
from ppp_pin.environment import ElasticPlane
from ppp_pin.experiments.arms import load_arm
from ppp_pin.sim import _additive, simulate
from ppp_pin.trajectory import Constant, CubicSpline, Sinusoid, Trajectory


@pytest.fixture(scope="module")
def ppp():
    return load_robot()


def _same(a: np.ndarray, b: np.ndarray) -> bool:
    a, b = np.asarray(a), np.asarray(b)
    return a.shape == b.shape and a.dtype == b.dtype and a.tobytes() == b.tobytes()


class PerSample:
    """The controller seen through the per-sample protocol only (no command/signals_at)."""

    def __init__(self, controller):
        self.controller = controller

    def reset(self):
        self.controller.reset()

    def __call__(self, t, q, dq, h_e):
        return self.controller(t, q, dq, h_e)


def _states(robot, count, seed):
    rng = np.random.default_rng(seed)
    for _ in range(count):
        q = rng.uniform(robot.q_lower, robot.q_upper)
        yield q, rng.normal(size=robot.nv), rng.normal(size=3) * 10.0


def _spline(points):
    return CubicSpline(times=(0.0, 0.1, 0.25), waypoints=tuple(map(tuple, points)))


def test_simulator_equals_a_plain_step_by_step_loop(ppp):
    law = JointPD(model=ppp, Kp=[400.0, 300.0, 200.0], Kd=80.0)
    controller = JointTracking(
        law=law, reference=Sinusoid(amplitude=(0.2, 0.3, 0.2), omega=9.0, offset=(0.15, 0.0, 0.15))
    )
    steps, dt, limit = 400, 1e-3, 50.0
    sim = simulate(
        ppp, controller, np.zeros(3), duration=steps * dt, torque_limit=limit, joint_limits="record"
    )
    model, data = ppp.model, ppp.data
    q, dq = np.zeros(3), np.zeros(3)
    rows = {"q": [], "dq": [], "tau": [], "tau_command": [], "x": []}
    events: dict[tuple[int, str], list[float]] = {}
    for k in range(steps + 1):
        t = k * dt
        pin.forwardKinematics(model, data, q)
        x = pin.updateFramePlacement(model, data, ppp.ee_frame_id).translation.copy()
        q_d, _, _ = controller.reference(t)
        command = law.Kp @ (q_d - q) - law.Kd @ dq + pin.computeGeneralizedGravity(model, data, q)
        tau = np.clip(command, -limit, limit)
        for key, value in zip(rows, (q, dq, tau, command, x)):
            rows[key].append(value.copy())
        if k == steps:
            break
        dq = dq + dt * pin.aba(model, data, q, dq, tau)
        q = pin.integrate(model, q, dq * dt)
        for index in range(3):
            for side, beyond in (
                ("lower", q[index] < ppp.q_lower[index] - 1e-9),
                ("upper", q[index] > ppp.q_upper[index] + 1e-9),
            ):
                if beyond:
                    event = events.setdefault((index, side), [t + dt, q[index]])
                    event[1] = (
                        min(event[1], q[index]) if side == "lower" else max(event[1], q[index])
                    )
    for key, values in rows.items():
        assert _same(getattr(sim, key), np.array(values)), key
    assert events, "the reference must leave the joint range for this test to mean something"
    recorded = {
        (ppp.joint_names.index(e.joint), e.side): [e.first_time, e.worst_value]
        for e in sim.limit_events
    }
    assert recorded == events


@pytest.mark.parametrize(
    "case",
    ["joint_pd", "joint_id", "joint_sine", "adaptive", "os_pd", "os_id", "impedance",
     "admittance", "force", "parallel"],
)  # fmt: skip
def test_fast_protocol_equals_the_per_sample_protocol(ppp, case):
    x0 = task_pose(ppp, np.zeros(3))
    points = np.array([x0, x0 + np.array([0.05, 0.04, -0.03]), x0 + np.array([0.08, 0.06, -0.05])])
    plane = ElasticPlane(
        stiffness=5e3, normal=(0.0, 1.0, 0.0), rest_position=tuple(x0 + np.array([0.0, 0.03, 0.0]))
    )
    Md = np.diag([2.0, 3.0, 1.5])
    if case == "joint_pd":
        controller = JointTracking(
            law=JointPD(model=ppp, Kp=400.0, Kd=80.0), reference=Constant((0.1, 0.1, 0.15))
        )
    elif case == "joint_id":
        controller = JointTracking(
            law=JointInverseDynamics(model=ppp, Kp=100.0, Kd=20.0),
            reference=_spline([[0, 0, 0], [0.05, -0.05, 0.1], [0.1, 0.05, 0.12]]),
            feedforward=True,
        )
    elif case == "joint_sine":
        controller = JointTracking(
            law=JointPD(model=ppp, Kp=400.0, Kd=80.0),
            reference=Sinusoid(amplitude=(0.05, 0.1, 0.05), omega=9.0, offset=(0.1, 0.0, 0.1)),
        )
    elif case == "adaptive":
        regressor = PinocchioRegressor(robot=ppp, columns=(0, 10, 20))
        law = SlotineLi(regressor=regressor, Lambda=20.0, KD=50.0, Gamma=[1.0, 2.0, 3.0])
        controller = AdaptiveTracking(
            law=law,
            reference=Sinusoid(amplitude=(0.05, 0.1, 0.05), omega=9.0, offset=(0.1, 0.0, 0.1)),
            theta0=[2.0, 2.0, 1.5],
        )
    elif case == "admittance":
        law = Admittance(model=ppp, Mt=Md, Kdt=50.0, Kpt=300.0, Kp=2500.0, Kd=100.0)
        controller = AdmittanceController(law=law, reference=_spline(points))
    elif case in ("force", "parallel"):
        parallel = case == "parallel"
        law = ForceControl(model=ppp, Md=Md, Kd=120.0, Kp=900.0, Kf=5e-3, Ki=0.1, parallel=parallel)
        f_d = _spline([[0.0, 0.0, 0.0], [0.0, 5.0, 0.0], [0.0, 10.0, 0.0]])
        controller = ForceController(
            law=law, f_d=f_d, x_d=_spline(points) if parallel else None, x_I0=None
        )
    elif case == "os_pd":
        controller = TaskTracking(
            law=OperationalPD(model=ppp, Kp=400.0, Kd=80.0), reference=Constant(tuple(points[-1]))
        )
    elif case == "os_id":
        controller = TaskTracking(
            law=OperationalInverseDynamics(model=ppp, Kp=100.0, Kd=20.0),
            reference=_spline(points),
            feedforward=True,
        )
    else:
        controller = TaskTracking(
            law=Impedance(model=ppp, Md=2.0, Kd=60.0, Kp=500.0),
            reference=_spline(points),
            feedforward=True,
            force_feedback=True,
        )
    if not case.startswith(("impedance", "admittance", "force", "parallel")):
        plane = None
    kwargs = dict(duration=0.3, torque_limit=50.0, environment=plane)
    if not case.startswith(
        ("joint", "adaptive")
    ):  # the simulator's x_e, J_P go to the law (same robot only)
        assert controller.uses_kinematics(ppp) and not controller.uses_kinematics(load_robot())
    fast = simulate(ppp, controller, np.zeros(3), **kwargs)
    plain = simulate(ppp, PerSample(controller), np.zeros(3), **kwargs)
    for key in ("t", "q", "dq", "tau", "tau_command", "x", "h_e"):
        assert _same(getattr(fast, key), getattr(plain, key)), key
    assert fast.signals.keys() == plain.signals.keys()
    for key in plain.signals:
        assert _same(fast.signals[key], plain.signals[key]), key
    if plane is not None:
        assert np.any(plain.h_e != 0.0), "the contact case must touch the plane"
    again = simulate(ppp, controller, np.zeros(3), **kwargs)  # reset() restarts the state
    for key in plain.signals:
        assert _same(again.signals[key], plain.signals[key]), key


def test_kernels_equal_the_public_functions(ppp):
    terms = dynamics._Terms(ppp)
    for q, dq, _ in _states(ppp, 50, seed=1):
        assert _same(terms.mass_matrix(q), dynamics.mass_matrix(ppp, q))
        assert _same(terms.gravity(q), dynamics.gravity(ppp, q))
        assert _same(terms.nonlinear_effects(q, dq), dynamics.nonlinear_effects(ppp, q, dq))
        assert _same(terms.task_jacobian(q, "position"), dynamics.task_jacobian(ppp, q))
        assert _same(terms.placed_position(), task_pose(ppp, q))
        a = np.sin(q) * 3.0
        assert _same(
            terms.reduced_acceleration(q, dq, a, "position"),
            a - dynamics.task_jacobian_dot_times_dq(ppp, q, dq),
        )


@pytest.mark.parametrize("arm", [None, "ur5", "panda"])
def test_crba_returns_a_symmetric_matrix_and_the_kernel_equals_mass_matrix(ppp, arm):
    """_Terms.mass_matrix is pin.crba(...) + 0.0: it relies on the binding's make_symmetric."""
    robot = ppp if arm is None else load_arm(arm)
    terms = dynamics._Terms(robot)
    rng = np.random.default_rng(6)
    for _ in range(20):
        q = rng.uniform(np.maximum(robot.q_lower, -3.0), np.minimum(robot.q_upper, 3.0))
        robot.data.M[:] = np.nan  # a lower triangle left to CRBA alone would stay NaN
        B = pin.crba(robot.model, robot.data, q)
        assert _same(B, B.T.copy())
        assert np.any(B[np.triu_indices(robot.nv, 1)] != 0.0)  # the lower copy is checked
        assert _same(terms.mass_matrix(q), dynamics.mass_matrix(robot, q))
    signed = np.array([[-0.0, 1.0], [1.0, -0.0]])
    assert _same(signed + 0.0, np.triu(signed) + np.triu(signed, 1).T)


def test_laws_kernels_equal_their_validated_torque(ppp):
    Md = np.diag([2.0, 3.0, 1.5])
    laws = {
        "os_pd": OperationalPD(model=ppp, Kp=[400.0, 300.0, 200.0], Kd=80.0),
        "os_pd_no_g": OperationalPD(model=ppp, Kp=400.0, Kd=80.0, gravity_compensation=False),
        "os_id": OperationalInverseDynamics(model=ppp, Kp=100.0, Kd=20.0),
        "impedance": Impedance(model=ppp, Md=Md, Kd=60.0, Kp=500.0),
        "admittance": Admittance(model=ppp, Mt=Md, Kdt=50.0, Kpt=300.0, Kp=100.0, Kd=20.0),
        "force": ForceControl(model=ppp, Md=Md, Kd=60.0, Kp=500.0, Kf=1e-3, Ki=2e-3),
        "parallel": ForceControl(
            model=ppp, Md=Md, Kd=60.0, Kp=500.0, Kf=1e-3, Ki=2e-3, parallel=True
        ),
    }
    rng = np.random.default_rng(2)
    for q, dq, h_e in _states(ppp, 20, seed=3):
        x, dx, ddx = rng.normal(size=(3, 3))
        arguments = {
            "os_pd": (x,),
            "os_pd_no_g": (x,),
            "os_id": (x, dx, ddx),
            "impedance": (x, dx, ddx, h_e),
            "admittance": (x, dx, ddx, h_e),
            "force": (h_e, x),
            "parallel": (h_e, x, dx),
        }
        for name, law in laws.items():
            assert _same(
                law._torque(q, dq, *arguments[name]), law.torque(q, dq, *arguments[name])
            ), name


def test_public_torque_still_validates(ppp):
    law = OperationalInverseDynamics(model=ppp, Kp=100.0, Kd=20.0)
    with pytest.raises(Exception, match="q must have shape"):
        law.torque(np.zeros(2), np.zeros(3), np.zeros(3), np.zeros(3), np.zeros(3))
    with pytest.raises(Exception, match="dq must be finite"):
        law.torque(np.zeros(3), [np.nan, 0, 0], np.zeros(3), np.zeros(3), np.zeros(3))


def test_lapack_solve_equals_numpy_and_raises_on_singular():
    rng = np.random.default_rng(4)
    for size in (3, 6):
        for _ in range(200):
            A, b = rng.normal(size=(size, size)), rng.normal(size=size)
            assert _same(_solve(A, b), np.linalg.solve(A, b))
    with pytest.raises(np.linalg.LinAlgError), np.errstate(invalid="ignore"):
        _solve(np.zeros((3, 3)), np.ones(3))


def test_vectorised_sampling_equals_calls_at_each_time():
    rng = np.random.default_rng(5)
    t = np.concatenate(
        [np.arange(2001) * 1e-3, [-1.0, 0.0, 0.5, 1.2, 2.0, 3.0], rng.uniform(-1.0, 3.0, 500)]
    )
    trajectories = [
        CubicSpline(
            times=(0.0, 0.5, 1.2, 2.0), waypoints=tuple(map(tuple, rng.normal(size=(4, 3))))
        ),
        CubicSpline(
            times=(0.0, 1.0, 2.0), waypoints=((0.0,), (1.0,), (0.5,)), velocities="heuristic"
        ),
        Sinusoid(
            amplitude=(0.1, 0.2, 0.05), omega=(1.0, 2.0, np.pi), phase=0.3, offset=(0.0, 1.0, 2.0)
        ),
        Constant((0.1, -0.0, 0.3)),
    ]
    for trajectory in trajectories:
        fast = trajectory.sample(t)
        slow = Trajectory.sample(trajectory, t)
        for a, b in zip(fast, slow):
            assert _same(a, b), type(trajectory).__name__
        for time in (-1.0, 0.7, 5.0):
            for a, b in zip(trajectory._shared(time), trajectory(time)):
                assert _same(a, b)
        table = trajectory._tabulated(t[:2001])
        for time in [*t[:2001:7].tolist(), -1.0, 0.0005, 5.0]:  # tabulated, then not
            for a, b in zip(table(time), trajectory(time)):
                assert _same(a, b), (type(trajectory).__name__, time)


def test_pose_task_signals_split_into_metres_and_radians_in_both_protocols():
    """A pose task logs x_d (N, 3) [m] and phi_d (N, 3) [rad], f_d and mu_d, fast or not."""
    from ppp_pin.experiments.arms import UR5_Q0

    ur5 = load_arm("ur5")
    q0 = np.array(UR5_Q0)
    x0 = task_pose(ur5, q0, "pose")
    reference = CubicSpline(times=(0.0, 0.05), waypoints=(tuple(x0), tuple(x0 + 0.01)))
    plane = ElasticPlane(
        stiffness=2e3, normal=(0.0, 0.0, 1.0), rest_position=(0.0, 0.0, x0[2] + 0.05)
    )
    controllers = {
        "x_d": TaskTracking(
            law=OperationalInverseDynamics(model=ur5, Kp=100.0, Kd=20.0, task="pose"),
            reference=reference,
            feedforward=True,
        ),
        "f_d": ForceController(
            law=ForceControl(model=ur5, Md=1.0, Kd=60.0, Kp=400.0, Kf=1e-3, Ki=0.05, task="pose"),
            f_d=Constant((1.0, 2.0, 3.0, 0.1, 0.2, 0.3)),
        ),
    }
    for name, controller in controllers.items():
        kwargs = dict(duration=0.06, environment=plane)
        fast = simulate(ur5, controller, q0, **kwargs)
        plain = simulate(ur5, PerSample(controller), q0, **kwargs)
        assert fast.signals.keys() == plain.signals.keys()
        for key in plain.signals:
            assert _same(fast.signals[key], plain.signals[key]), key
        rows = len(fast.t)
        if name == "x_d":
            x_d, dx_d, ddx_d = reference.sample(fast.t)
            for key, full in (("x_d", x_d), ("dx_d", dx_d), ("ddx_d", ddx_d)):
                angular = {"x_d": "phi_d", "dx_d": "dphi_d", "ddx_d": "ddphi_d"}[key]
                assert _same(fast.signals[key], full[:, :3].copy()), key
                assert _same(fast.signals[angular], full[:, 3:].copy()), angular
        else:
            assert np.array_equal(fast.signals["f_d"], np.tile([1.0, 2.0, 3.0], (rows, 1)))
            assert np.array_equal(fast.signals["mu_d"], np.tile([0.1, 0.2, 0.3], (rows, 1)))
            assert fast.signals["x_F"].shape == (rows, 6)


@pytest.mark.parametrize("arm", [None, "ur5", "panda"])
def test_additive_joints_integrate_as_a_plain_sum(arm):
    """The simulator writes q + dt q̇ with np.add for models of 1-DoF revolute and prismatic
    joints: it must be pin.integrate's result, bit for bit."""
    robot = load_robot() if arm is None else load_arm(arm)
    assert _additive(robot.model)
    rng = np.random.default_rng(7)
    for _ in range(200):
        q = rng.uniform(robot.q_lower, robot.q_upper)
        v = rng.normal(size=robot.nv) * 10.0 ** rng.integers(-6, 1)
        assert _same(pin.integrate(robot.model, q, v), q + v)


def test_a_model_with_a_continuous_joint_is_not_additive(tmp_path):
    text = load_robot().urdf.read_text()
    path = tmp_path / "continuous.urdf"
    path.write_text(text.replace('type="prismatic"', 'type="continuous"', 1))
    robot = load_robot(path)
    assert robot.nq == robot.nv + 1
    assert not _additive(robot.model)


def test_loaded_robots_own_their_models(tmp_path):
    """load_robot caches the parsed file; each robot still gets a model of its own, and an
    edited file is read again."""
    first, second = load_robot(), load_robot()
    assert first.model is not second.model and first.data is not second.data
    heavy = pin.Inertia(10.0, np.zeros(3), np.eye(3))
    first.model.inertias[1] = heavy
    assert first.model.inertias[1].mass == 10.0
    assert second.model.inertias[1].mass == load_robot().model.inertias[1].mass == 2.88
    path = tmp_path / "ppp.urdf"
    path.write_text(load_robot().urdf.read_text())
    assert load_robot(path).model.inertias[1].mass == 2.88
    path.write_text(path.read_text().replace('<mass value="2.88"', '<mass value="3.5"', 1))
    assert load_robot(path).model.inertias[1].mass == 3.5


def test_a_non_additive_model_is_integrated_by_pinocchio(tmp_path):
    """With a continuous joint (q = (cos θ, sin θ)) the simulator goes through pin.integrate."""
    path = tmp_path / "continuous.urdf"
    path.write_text(
        load_robot().urdf.read_text().replace('type="prismatic"', 'type="continuous"', 1)
    )
    robot = load_robot(path)

    class Damper:
        def reset(self):
            pass

        def __call__(self, t, q, dq, h_e):
            return np.array([1.0, 0.0, 0.0]) - 2.0 * dq, {}

    q0 = pin.neutral(robot.model)
    sim = simulate(robot, Damper(), q0, duration=0.2, torque_limit=np.inf, joint_limits="record")
    q, dq = q0.copy(), np.zeros(3)
    for k in range(200):
        assert _same(sim.q[k], q) and _same(sim.dq[k], dq), k
        tau = np.array([1.0, 0.0, 0.0]) - 2.0 * dq
        dq = dq + 1e-3 * pin.aba(robot.model, robot.data, q, dq, tau)
        q = pin.integrate(robot.model, q, dq * 1e-3)
    assert _same(sim.q[200], q)
    assert abs(np.arctan2(q[1], q[0])) > 1e-3  # the joint turned


def test_linalg_kernels_equal_numpy_and_raise_as_numpy():
    from ppp_pin import _linalg

    rng = np.random.default_rng(11)
    for n in (3, 6, 7):
        for _ in range(50):
            A, S = rng.normal(size=(n, n)), rng.normal(size=(n, n))
            S = S @ S.T
            b, Bm = rng.normal(size=n), rng.normal(size=(n, 4))
            assert _same(_linalg.solve(A, b), np.linalg.solve(A, b))
            assert _same(_linalg.solve(A, Bm), np.linalg.solve(A, Bm))
            assert _same(_linalg.inv(A), np.linalg.inv(A))
            assert _same(_linalg.eigvalsh(S), np.linalg.eigvalsh(S))
    singular = np.zeros((3, 3))
    with np.errstate(invalid="ignore"):
        for call in (
            lambda: _linalg.inv(singular),
            lambda: _linalg.solve(singular, np.ones(3)),
            lambda: _linalg.solve(singular, np.ones((3, 2))),
        ):
            with pytest.raises(np.linalg.LinAlgError, match="Singular matrix"):
                call()


@pytest.mark.parametrize("arm", ["ur5", "panda"])
def test_pose_kernels_equal_the_public_pose_functions(arm):
    robot = load_arm(arm)
    terms = dynamics._Terms(robot)
    rng = np.random.default_rng(12)
    for _ in range(30):
        q = rng.uniform(np.maximum(robot.q_lower, -3.0), np.minimum(robot.q_upper, 3.0))
        dq, a = rng.normal(size=robot.nv), rng.normal(size=6)
        x_e, J_A = terms.pose_and_jacobian(q)
        assert _same(x_e, task_pose(robot, q, "pose"))
        assert _same(J_A, dynamics.task_jacobian(robot, q, "pose"))
        expected = a - dynamics.task_jacobian_dot_times_dq(robot, q, dq, "pose")
        assert _same(terms.reduced_acceleration(q, dq, a, "pose"), expected)
        other = q + 0.1  # pieces of another q are not reused
        expected = a - dynamics.task_jacobian_dot_times_dq(robot, other, dq, "pose")
        assert _same(terms.reduced_acceleration(other, dq, a, "pose"), expected)


_MESH_URDF = """<?xml version="1.0"?>
<robot name="one">
  <link name="base"/>
  <link name="l1">
    <visual><geometry><mesh filename="package://mypkg/m.stl"/></geometry></visual>
    <inertial><mass value="1.5"/><inertia ixx="0.05" ixy="0" ixz="0" iyy="0.04" iyz="0" izz="0.01"/>
    </inertial>
  </link>
  <joint name="j1" type="prismatic"><parent link="base"/><child link="l1"/><axis xyz="0 0 1"/>
    <limit lower="-0.5" upper="0.5" effort="40" velocity="5"/></joint>
  <link name="ee"/>
  <joint name="fix" type="fixed"><parent link="l1"/><child link="ee"/></joint>
</robot>
"""


def _stl(path, size):
    """An ASCII STL triangle reaching ``size`` [m] along x."""
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(
        "solid t\nfacet normal 0 0 1\nouter loop\n"
        f"vertex 0 0 0\nvertex {size} 0 0\nvertex 0 {size} 0\n"
        "endloop\nendfacet\nendsolid t\n"
    )


def _mesh_size(robot):
    return round(float(np.max(robot.visual_model.geometryObjects[0].geometry.vertices())), 6)


def test_load_robot_cache_sees_every_change_of_what_it_loaded(tmp_path, monkeypatch):
    """The cache of load_robot returns a new build when the URDF's text, a mesh file or the
    folder a relative package dir names changes, even when a copy keeps the mtime and size."""
    urdf = tmp_path / "one.urdf"
    urdf.write_text(_MESH_URDF)
    for folder, size in (("a", 0.1), ("b", 0.5)):
        _stl(tmp_path / folder / "pk" / "mypkg" / "m.stl", size)
    monkeypatch.chdir(tmp_path / "a")
    assert _mesh_size(load_robot(urdf, package_dirs=["pk"])) == 0.1
    monkeypatch.chdir(tmp_path / "b")  # the same relative package dir, another folder
    assert _mesh_size(load_robot(urdf, package_dirs=["pk"])) == 0.5
    _stl(tmp_path / "b" / "pk" / "mypkg" / "m.stl", 0.7)  # the mesh edited in place
    assert _mesh_size(load_robot(urdf, package_dirs=["pk"])) == 0.7
    stat = urdf.stat()
    urdf.write_text(_MESH_URDF.replace('mass value="1.5"', 'mass value="2.5"'))  # same size
    os.utime(urdf, ns=(stat.st_atime_ns, stat.st_mtime_ns))  # as cp -p or tar would leave it
    assert urdf.stat().st_size == stat.st_size
    assert load_robot(urdf, package_dirs=["pk"]).model.inertias[1].mass == 2.5


def test_binders_call_a_subclass_s_overrides_of_the_public_helpers(ppp):
    """The binders use a law's unvalidated kernels only where the public method is ppp-pin's
    own: a subclass overriding compliant_frame_acceleration, position_reference or
    integral_rate is called, every sample."""
    calls = {"frame": 0, "reference": 0, "rate": 0}

    class CountingAdmittance(Admittance):
        def compliant_frame_acceleration(self, z, dz, h_A):
            calls["frame"] += 1
            return super().compliant_frame_acceleration(z, dz, h_A)

    class CountingForce(ForceControl):
        def position_reference(self, force_error, x_I):
            calls["reference"] += 1
            return super().position_reference(force_error, x_I)

        def integral_rate(self, force_error):
            calls["rate"] += 1
            return super().integral_rate(force_error)

    x0 = task_pose(ppp, np.zeros(3))
    admittance = CountingAdmittance(model=ppp, Mt=1.0, Kdt=50.0, Kpt=300.0, Kp=2500.0, Kd=100.0)
    simulate(ppp, AdmittanceController(admittance, Constant(tuple(x0))), np.zeros(3), duration=0.01)
    force = CountingForce(model=ppp, Md=1.0, Kd=120.0, Kp=900.0, Kf=5e-3, Ki=0.1)
    controller = ForceController(law=force, f_d=Constant((0.0, 1.0, 0.0)))
    simulate(ppp, controller, np.zeros(3), duration=0.01)
    assert calls == {"frame": 11, "reference": 11, "rate": 11}
