"""The arm experiments of issue 8 (UR5, Panda) against theory, Pinocchio and the report's laws.

References are independent of the runs: the equations of motion with Pinocchio's own B, C, g
at the logged states, steady states computed from the gains and environment recorded in the
result, the exactness of the null-space projection, and the first-order convergence of the
sampling error. Tolerances are stated where they are used.
"""

from __future__ import annotations

import json

import numpy as np
import pinocchio as pin
import pytest

from ppp_pin import dynamics, experiments
from ppp_pin.cli import main
from ppp_pin.control.operational import OperationalInverseDynamics, task_pose
from ppp_pin.control.redundancy import Redundancy
from ppp_pin.control.references import TaskReference
from ppp_pin.errors import DimensionError, ExperimentError, InvalidArgumentError, URDFError
from ppp_pin.experiments import RunConfig
from ppp_pin.experiments.arm_base import ARMS, UR5_Q0, load_arm
from ppp_pin.robot import load_robot
from ppp_pin.state import RobotState

ARM_EXPERIMENTS = (
    "ur5_joint_inverse_dynamics",
    "ur5_operational_inverse_dynamics",
    "ur5_impedance_contact",
    "panda_operational_inverse_dynamics",
    "panda_force_control",
)
#: the UR5's wrist singularity family: q5 = 0 aligns the axes of joints 4 and 6
WRIST = np.array([0.3, -1.3, 1.7, -0.4, 0.0, 0.0])


@pytest.fixture(scope="module")
def runs(default_run) -> dict[str, experiments.ExperimentResult]:
    return {name: default_run(name) for name in ARM_EXPERIMENTS}


@pytest.fixture(scope="module")
def ur5():
    return load_arm("ur5")


@pytest.fixture(scope="module")
def panda():
    return load_arm("panda")


def _wrist_pose(robot, q5: float) -> tuple[float, ...]:
    q = WRIST.copy()
    q[4] = q5
    return tuple(task_pose(robot, q, "pose"))


# --- robots ------------------------------------------------------------------------------


def test_panda_fingers_locked_keep_their_mass(panda):
    full = pin.buildModelFromUrdf(ARMS["panda"].load_arguments()["urdf"])
    assert full.nv == 9 and panda.nv == 7
    assert panda.joint_names == [f"panda_joint{i}" for i in range(1, 8)]
    assert panda.locked_joints == ("panda_finger_joint1", "panda_finger_joint2")
    total = sum(inertia.mass for inertia in full.inertias)
    assert sum(inertia.mass for inertia in panda.model.inertias) == pytest.approx(total, rel=1e-12)
    assert len(panda.visual_model.geometryObjects) > 0


def test_locking_an_unknown_joint_lists_the_joints():
    urdf = ARMS["panda"].load_arguments()["urdf"]
    with pytest.raises(URDFError, match="panda_finger_joint1") as info:
        load_robot(urdf, ee_frame="panda_hand", locked_joints=["finger"])
    assert "'finger'" in str(info.value)


def test_torque_limit_none_means_urdf_effort_limits(runs, ur5, panda):
    assert RunConfig(torque_limit=None).torque_limit is None
    with pytest.raises(ValueError):
        RunConfig(torque_limit=-1.0)
    assert np.array_equal(runs["ur5_joint_inverse_dynamics"].sim.torque_limit, ur5.effort_limit)
    assert np.array_equal(runs["panda_force_control"].sim.torque_limit, panda.effort_limit)


# --- registry, files ----------------------------------------------------------------------


def test_registered_after_the_report_and_listed(capsys):
    names = experiments.names()
    assert names[-5:] == ARM_EXPERIMENTS
    assert all(experiments.get(name).section == 16 for name in ARM_EXPERIMENTS)
    assert main(["list"]) == 0
    listed = capsys.readouterr().out
    assert all(name in listed for name in ARM_EXPERIMENTS)


def test_result_files_carry_the_robot_and_the_orientation(runs, tmp_path):
    result = runs["panda_operational_inverse_dynamics"]
    paths = result.save(tmp_path)
    arrays = np.load(paths["npz"])
    rows = len(result.sim.t)
    assert arrays["x"].shape == (rows, 3)
    for key in ("x_d", "dx_d", "ddx_d", "phi", "phi_d", "dphi_d", "ddphi_d"):  # m and rad apart
        assert arrays[key].shape == (rows, 3), key
    assert arrays["mu_min"].shape == arrays["task_damping"].shape == (rows,)
    summary = json.loads(paths["json"].read_text())
    assert summary["torque_limit"] == [87.0] * 4 + [12.0] * 3
    assert summary["controller"]["K_null"] == (20.0 * np.eye(7)).tolist()
    reloaded = load_robot(**summary["robot_load"])
    assert reloaded.nv == 7 and reloaded.ee_frame == "panda_hand_tcp"
    assert np.allclose(task_pose(reloaded, result.sim.q[-1], "pose")[:3], result.sim.x[-1])
    assert paths["png"].stat().st_size > 0


def test_scopes_show_joints_for_joint_runs_and_angles_for_pose_runs(runs):
    from ppp_pin import plotting

    labels = [a.get_ylabel() for a in plotting.scope(runs["ur5_joint_inverse_dynamics"]).axes]
    assert any("shoulder_pan_joint" in label for label in labels)
    labels = [a.get_ylabel() for a in plotting.scope(runs["ur5_impedance_contact"]).axes]
    assert {"φ [rad]", "θ [rad]", "ψ [rad]"} <= set(labels)


# --- equations of motion on the logs -------------------------------------------------------


@pytest.mark.parametrize("name", ARM_EXPERIMENTS)
def test_logged_arrays_satisfy_the_equations_of_motion(runs, name):
    """B(q) q̈ + C(q, q̇) q̇ + F_v q̇ + g(q) = τ − J_Pᵀ h_e with Pinocchio's own terms.

    Semi-implicit Euler: q̈_k = (q̇_{k+1} − q̇_k)/dt, τ_k and h_e,k of row k. Residual below
    1e-6 N m (rounding of the finite difference: |q̇| eps / dt ~ 1e-12).
    """
    result = runs[name]
    robot = load_robot(**result.robot_load)
    model, data = robot.model, robot.data
    sim = result.sim
    dt = sim.settings.dt
    rows = range(0, len(sim.t) - 1, 7)
    worst = 0.0
    for k in rows:
        q, dq = sim.q[k], sim.dq[k]
        ddq = (sim.dq[k + 1] - dq) / dt
        B = pin.crba(model, data, q)
        B = np.triu(B) + np.triu(B, 1).T
        C = pin.computeCoriolisMatrix(model, data, q, dq)
        g = pin.computeGeneralizedGravity(model, data, q)
        J = pin.computeFrameJacobian(
            model, data, q, robot.ee_frame_id, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
        )[:3]
        lhs = B @ ddq + C @ dq + np.asarray(model.damping) * dq + g
        worst = max(worst, float(np.max(np.abs(lhs - (sim.tau[k] - J.T @ sim.h_e[k])))))
    assert worst < 1e-6
    if sim.environment is not None:
        assert np.any(sim.h_e[list(rows)] != 0), "the check must cover rows in contact"


# --- tracking ------------------------------------------------------------------------------

#: inverse dynamics with the exact model: only the 1 ms zero-order hold leaves an error,
#: of the order dt × (jump of the reference's acceleration) / K_D ~ 1e-4; bounds 10x that,
#: far below the motions (0.3-0.9 rad on the joints, 0.1-0.2 m and 0.3-0.6 rad on the pose).
JOINT_TOL = 1e-3  # rad
POSITION_TOL = 1e-3  # m
ANGLE_TOL = 2e-3  # rad


def test_ur5_joint_inverse_dynamics_tracks(runs):
    result = runs["ur5_joint_inverse_dynamics"]
    error = result.sim.signals["q_d"] - result.sim.q
    assert np.max(np.abs(error)) < JOINT_TOL
    assert np.max(np.ptp(result.sim.signals["q_d"], axis=0)) > 0.5
    assert not result.sim.saturated


@pytest.mark.parametrize(
    "name", ["ur5_operational_inverse_dynamics", "panda_operational_inverse_dynamics"]
)
def test_operational_inverse_dynamics_tracks_the_pose(runs, name):
    result = runs[name]
    x_d, phi_d = result.sim.signals["x_d"], result.sim.signals["phi_d"]
    assert np.max(np.abs(x_d - result.sim.x)) < POSITION_TOL
    angle_error = np.angle(np.exp(1j * (phi_d - result.arrays["phi"])))
    assert np.max(np.abs(angle_error)) < ANGLE_TOL
    assert np.max(np.ptp(x_d, axis=0)) > 0.1 and np.max(np.ptp(phi_d, axis=0)) > 0.3
    assert result.metrics["damped_fraction"] == 0.0
    assert result.metrics["min_abs_sin_theta"] > 0.3
    assert not result.sim.saturated


def test_sampling_error_halves_with_the_step():
    """The residual tracking error is the sampling's: first order in dt (ratio 0.5 ± 0.15)."""
    errors = []
    for dt in (1e-3, 5e-4):
        result = experiments.run("ur5_operational_inverse_dynamics", duration=1.0, dt=dt)
        errors.append(np.max(np.abs(result.sim.signals["x_d"] - result.sim.x)))
    assert 0.35 < errors[1] / errors[0] < 0.65


# --- contact ---------------------------------------------------------------------------------


def test_ur5_impedance_balance_along_the_wall_normal(runs):
    """At rest K_P (x_d − x_e) = K (x_e − x_r) along n, from the recorded gains and wall."""
    result = runs["ur5_impedance_contact"]
    env = result.environment
    n = np.asarray(env["normal"])
    K = env["stiffness"]
    Kp = float(n @ np.asarray(result.controller["Kp"])[:3, :3] @ n)
    x_d = float(n @ result.sim.signals["x_d"][-1])
    x_r = float(n @ np.asarray(env["rest_position"]))
    expected = (Kp * x_d + K * x_r) / (Kp + K)
    window = slice(-200, None)
    x_e = result.sim.x[window] @ n
    assert x_d - x_r > 0.01 and expected - x_r > 1e-3  # the reference is well inside the wall
    assert np.max(np.abs(x_e - expected)) < 1e-5  # m
    assert np.max(np.abs(result.sim.h_e[window] @ n - K * (expected - x_r))) < 0.02  # N
    free = result.sim.x[window] - np.outer(result.sim.x[window] @ n, n)
    target = result.sim.signals["x_d"][-1] - (x_d * n)
    assert np.max(np.abs(free - target)) < 1e-5  # tangential axes reach x_d


def test_panda_force_control_reaches_the_desired_force(runs):
    """f_e → f_d (integral action), hence n·x_e → n·x_r + f_d / K; orientation held."""
    result = runs["panda_force_control"]
    env = result.environment
    n = np.asarray(env["normal"])
    rows = len(result.sim.t)
    assert result.sim.signals["f_d"].shape == result.sim.signals["mu_d"].shape == (rows, 3)
    assert not result.sim.signals["mu_d"].any()  # no desired moment
    f_d = float(n @ result.sim.signals["f_d"][-1])
    window = slice(-200, None)
    force = result.sim.h_e[window] @ n
    assert f_d > 0 and result.sim.h_e[0].any() == 0.0  # starts out of contact
    assert np.max(np.abs(force - f_d)) < 1e-3  # N
    expected = float(n @ np.asarray(env["rest_position"])) + f_d / env["stiffness"]
    assert np.max(np.abs(result.sim.x[window] @ n - expected)) < 1e-6  # m
    phi = result.arrays["phi"]
    assert np.max(np.abs(phi[-1] - phi[0])) < 1e-4  # rad


# --- redundancy: the null-space posture term ------------------------------------------------


@pytest.fixture(scope="module")
def panda_without_posture() -> experiments.ExperimentResult:
    return experiments.run("panda_operational_inverse_dynamics", K_null=0.0, D_null=0.0)


def test_posture_term_does_not_disturb_the_task(runs, panda_without_posture):
    """J_A B⁻¹ (I − J_Aᵀ J_A^{#T}) = 0: the task motion is the same whatever K_null.

    Joints differ by tenths of a radian, the pose by no more than the sampling error.
    """
    with_posture = runs["panda_operational_inverse_dynamics"]
    assert np.max(np.abs(with_posture.sim.q - panda_without_posture.sim.q)) > 0.1
    assert np.max(np.abs(with_posture.sim.x - panda_without_posture.sim.x)) < 5e-5  # m
    phi_gap = with_posture.arrays["phi"] - panda_without_posture.arrays["phi"]
    assert np.max(np.abs(phi_gap)) < 2e-4  # rad


def test_posture_term_pulls_the_self_motion_to_the_posture(runs, panda, panda_without_posture):
    """At rest the posture potential is stationary on the self-motion manifold:
    (I − J_Aᵀ J_A^{#T}) K_null (q − q_posture) = 0; without the term the self-motion drifts."""
    result = runs["panda_operational_inverse_dynamics"]
    q_posture = np.asarray(result.controller["q_posture"])
    K_null = np.asarray(result.controller["K_null"])
    projection = Redundancy(q_posture=q_posture, K_null=K_null)

    def stationarity(q):
        J_A = dynamics.task_jacobian(panda, q, "pose")
        inverse = projection.inverse(J_A, dynamics.mass_matrix(panda, q))
        return np.linalg.norm(projection.null_space_torque(J_A, inverse, q, np.zeros(7)))

    start, end = stationarity(result.sim.q[0]), stationarity(result.sim.q[-1])
    assert end < 1e-2 * start
    final = np.linalg.norm(result.sim.q[-1] - q_posture)
    assert final < 0.7 * np.linalg.norm(panda_without_posture.sim.q[-1] - q_posture)
    assert final < 0.7 * np.linalg.norm(result.sim.q[0] - q_posture)


def test_projector_is_exact_and_the_inverse_is_a_right_inverse(panda):
    rng = np.random.default_rng(8)
    redundancy = Redundancy(q_posture=np.zeros(7), K_null=5.0, D_null=1.0)
    for _ in range(5):
        q = rng.uniform(panda.q_lower, panda.q_upper)
        J_A = dynamics.task_jacobian(panda, q, "pose")
        B = dynamics.mass_matrix(panda, q)
        inverse = redundancy.inverse(J_A, B)
        if inverse.damped:
            continue
        assert np.allclose(J_A @ inverse.J_sharp, np.eye(6), atol=1e-8)
        tau_null = redundancy.null_space_torque(J_A, inverse, q, rng.normal(size=7))
        assert np.max(np.abs(J_A @ np.linalg.solve(B, tau_null))) < 1e-9


def test_redundancy_refuses_bad_settings(panda):
    with pytest.raises(InvalidArgumentError):
        Redundancy(singular_threshold=-1.0)
    with pytest.raises(InvalidArgumentError, match="q_posture"):
        Redundancy(K_null=1.0)
    with pytest.raises(DimensionError, match="nv = 7"):
        OperationalInverseDynamics(model=panda, Kp=1.0, Kd=1.0, task="pose")
    with pytest.raises(DimensionError, match="q_posture has 6"):
        OperationalInverseDynamics(
            model=panda,
            Kp=1.0,
            Kd=1.0,
            task="pose",
            redundancy=Redundancy(q_posture=np.zeros(6), K_null=1.0),
        )


# --- singularities -------------------------------------------------------------------------


def test_ur5_through_the_wrist_singularity_is_damped_and_recorded(ur5):
    """q5 from 0.5 through 0 to −0.5: the damped inverse is engaged exactly where
    μ_min < μ_0, the run stays finite and within the effort limits, and the result says so."""
    result = experiments.run(
        "ur5_operational_inverse_dynamics",
        q0=(*WRIST[:4], 0.5, 0.0),
        times=(0.0, 1.0, 2.0),
        waypoints=(_wrist_pose(ur5, 0.0), _wrist_pose(ur5, -0.5)),
    )
    q5 = result.sim.q[:, 4]
    assert q5[0] > 0.4 and q5[-1] < -0.4  # the wrist went through q5 = 0
    mu, damping = result.arrays["mu_min"], result.arrays["task_damping"]
    mu_0 = result.controller["singular_threshold"]
    assert mu.min() < 1e-3 * mu_0
    assert np.array_equal(damping > 0, mu < mu_0)
    assert np.all(np.abs(q5[damping > 0]) < 0.2)
    assert 0 < result.metrics["damped_fraction"] < 0.2
    assert any("damped" in note for note in result.notes)
    assert np.all(np.isfinite(result.sim.tau_command)) and not result.sim.saturated
    assert np.max(np.abs(result.sim.signals["x_d"] - result.sim.x)) < POSITION_TOL


def test_damped_inverse_is_bounded_at_the_singular_configuration(ur5):
    """At q5 = 0, an acceleration demand along the lost direction: J_A⁻¹ explodes, J_A^# is
    bounded by ‖τ − n‖ ≤ ‖B‖ ‖B⁻¹J_Aᵀ‖ ‖a − J̇_A q̇‖ / μ_0 (module redundancy)."""
    mu_0 = 0.02
    q, dq = WRIST.copy(), np.zeros(6)
    J_A = dynamics.task_jacobian(ur5, q, "pose")
    directions = np.linalg.svd(J_A)[0]
    ddx_d = directions[:, -1] + directions[:, 0]  # the lost task direction and a regular one
    x = task_pose(ur5, q, "pose")
    zero = np.zeros(6)
    damped = OperationalInverseDynamics(
        model=ur5, Kp=0.0, Kd=0.0, task="pose", redundancy=Redundancy(singular_threshold=mu_0)
    ).torque(RobotState(ur5, q, dq), TaskReference(x, zero, ddx_d))
    B = dynamics.mass_matrix(ur5, q)
    n = dynamics.nonlinear_effects(ur5, q, dq)
    bound = np.linalg.norm(B, 2) * np.linalg.norm(np.linalg.solve(B, J_A.T), 2) / mu_0
    assert 0 < np.linalg.norm(damped - n) <= bound * np.linalg.norm(ddx_d)
    exact = OperationalInverseDynamics(model=ur5, Kp=0.0, Kd=0.0, task="pose")
    try:
        undamped = exact.torque(RobotState(ur5, q, dq), TaskReference(x, zero, ddx_d))
    except np.linalg.LinAlgError:
        return
    assert np.linalg.norm(undamped - n) > 1e3 * np.linalg.norm(damped - n)


def test_pose_reference_near_the_zyz_singularity_is_refused(ur5):
    start = task_pose(ur5, np.asarray(UR5_Q0), "pose")
    toward_pole = (*start[:3], start[3], 0.1, start[5])
    with pytest.raises(ExperimentError, match="min_sin_theta"):
        experiments.run(
            "ur5_operational_inverse_dynamics", times=(0.0, 1.0), waypoints=(toward_pole,)
        )


@pytest.mark.parametrize("name", ["ur5_impedance_contact", "panda_force_control"])
def test_diagnostics_recorded_during_the_run_equal_their_recomputation(runs, name):
    """mu_min and task_damping are recorded as the law computes them; recomputed afterwards
    from the logged states (a plain Redundancy) they are the same bits, and so is phi."""
    from ppp_pin.experiments.arm_base import recording_redundancy, task_diagnostics

    result = runs[name]
    fresh = recording_redundancy(result.config)  # the run's settings, nothing recorded: recomputed
    plain = Redundancy(
        singular_threshold=fresh.singular_threshold,
        q_posture=fresh.q_posture,
        K_null=fresh.K_null,
        D_null=fresh.D_null,
    )
    robot = load_arm(result.config.arm)
    again = task_diagnostics(robot, result.sim.q, "pose", plain)
    for key in ("mu_min", "task_damping", "phi"):
        assert again[key].tobytes() == np.asarray(result.arrays[key]).tobytes(), key
    assert np.isfinite(again["mu_min"]).all() and len(again["mu_min"]) == len(result.sim.t)


def test_changing_the_arm_rederives_its_start_and_way_points():
    """``--set arm=panda`` on the UR5 experiment: q0 and the way points become the Panda's own
    (defaults that depend on the arm follow it), the run stays inside the Panda's limits and
    tracks as critically damped inverse dynamics does (error ~ sampling, far below 1 mrad)."""
    from ppp_pin.experiments.arm_base import JOINT_WAYPOINTS, START

    config = experiments.config("ur5_joint_inverse_dynamics", arm="panda")
    assert config.q0 == START["panda"] and config.waypoints == JOINT_WAYPOINTS["panda"]
    result = experiments.run("ur5_joint_inverse_dynamics", arm="panda", duration=2.5)
    assert result.sim.q.shape[1] == 7 and not result.sim.limit_events
    assert not result.sim.saturated
    np.testing.assert_allclose(result.sim.q[0], START["panda"])
    assert np.max(np.abs(result.sim.signals["q_d"] - result.sim.q)) < 1e-3
    with pytest.raises(ExperimentError, match="q_posture"):  # a Panda-only field, named
        experiments.config("panda_force_control", arm="ur5")
