"""The report's operational families (sections 9-15) on the UR5 and the Panda, pose task.

Every check is against theory computed here from the gains and the plane the result records
(``controller``, ``environment``, ``config``, ``setup`` of NAME.json) and from Pinocchio
(CRBA, RNEA, frame placements), never against numbers copied from a run.
"""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pinocchio as pin
import pytest
from _motion import assert_equations_of_motion

from ppp_pin import experiments, kinematics
from ppp_pin.errors import ExperimentError
from ppp_pin.experiments import arm_base, derived, derived_task
from ppp_pin.robots import resolve_robot
from ppp_pin.rotations import wrap_angles

FAMILIES = (
    "operational_pd_gravity",
    "operational_pd_no_gravity",
    "operational_inverse_dynamics",
    "compliance_free",
    "compliance_contact",
    "impedance_free",
    "impedance_contact",
    "admittance_free",
    "admittance_contact",
    "force_control",
    "parallel_force_position",
)
ARMS = ("ur5", "panda")
CONTACT = ("compliance_contact", "impedance_contact", "admittance_contact")
FREE = ("compliance_free", "impedance_free", "admittance_free")


@pytest.fixture(scope="module")
def robots() -> dict:
    return {name: resolve_robot(name) for name in ARMS}


@pytest.fixture(scope="module")
def runs(robots) -> dict:
    """Every family's default derived run on both arms, once for the module (~10 s)."""
    return {
        (arm, name): experiments.run(name, robot=robots[arm]) for arm in ARMS for name in FAMILIES
    }


def _pose(robot, q: np.ndarray) -> np.ndarray:
    """(p, ZYZ φ) of the end effector from Pinocchio's frame placement."""
    data = robot.model.createData()
    pin.framesForwardKinematics(robot.model, data, q)
    placement = data.oMf[robot.ee_frame_id]
    return np.concatenate([placement.translation, kinematics.euler_zyz(placement.rotation)])


def _rest(result, rows: int = 100) -> np.ndarray:
    assert np.abs(result.sim.dq[-rows:]).max() < 1e-3, "not at rest at the end of the run"
    return result.sim.q[-rows:].mean(axis=0)


@pytest.mark.parametrize("arm", ARMS)
@pytest.mark.parametrize("name", FAMILIES)
def test_no_limit_no_saturation_off_the_singularities(runs, robots, arm, name):
    """joint_limits="stop": no limit touched; the nominal runs (all but the no-gravity variant)
    never saturate; |sin θ| >= 0.3 along the run (the ZYZ angles stay regular)."""
    robot, result = robots[arm], runs[arm, name]
    sim = result.sim
    assert sim.settings.joint_limits == "stop" and sim.limit_events == ()
    assert np.all(sim.q > robot.q_lower) and np.all(sim.q < robot.q_upper)
    if name != "operational_pd_no_gravity":
        assert not sim.saturated, result.notes
        assert np.all(np.abs(sim.tau_command) < sim.torque_limit)
    assert np.abs(np.sin(result.arrays["phi"][:, 1])).min() >= arm_base.MIN_SIN_THETA
    summary = result.summary()
    assert summary["setup"]["task"]["task"] == "pose"
    assert summary["controller"]["task"] == "pose"
    json.dumps(summary, allow_nan=False)


@pytest.mark.parametrize("arm", ARMS)
def test_targets_are_forward_kinematics_of_inside_configurations(robots, arm):
    robot = robots[arm]
    config = experiments.config("operational_pd_gravity", robot=robot)
    setup, task = config.setup, config.setup["task"]
    lower, upper = np.asarray(setup["box_lower"]), np.asarray(setup["box_upper"])
    span = upper - lower
    for q in (setup["q_start"], task["q_target_task"]):
        assert np.all(np.asarray(q) >= lower + 0.2 * span - 1e-12)
        assert np.all(np.asarray(q) <= upper - 0.2 * span + 1e-12)
    x_0 = _pose(robot, np.asarray(setup["q_start"]))
    x_d = _pose(robot, np.asarray(task["q_target_task"]))
    np.testing.assert_allclose(x_0, task["x_0"], atol=1e-12)
    np.testing.assert_allclose(wrap_angles(np.asarray(config.x_d) - x_d), 0.0, atol=1e-12)
    assert config.q0 == config.q_start
    if robot.nv > 6:
        assert config.q_posture == config.q_start  # the null-space posture at q_s
    else:
        assert config.q_posture is None


@pytest.mark.parametrize("arm", ARMS)
def test_gains_from_the_inertia_bounds_and_the_efforts(robots, arm):
    """K_P = λ ω², K_D = 2 ζ √(K_P λ) per block (λ_P, λ_O the largest eigenvalues of the
    position and orientation blocks of B_A on the joint segment q_s → q_s + Δ), and the PD's
    initial demand |J_Aᵀ K_P x̃| within 0.6 (τ_max − ĝ) on every joint."""
    robot = robots[arm]
    config = experiments.config("operational_pd_gravity", robot=robot)
    setup = config.setup
    q_s, delta = np.asarray(setup["q_start"]), np.asarray(setup["delta"])
    data = robot.model.createData()
    lam_P = lam_O = 0.0
    for s in np.linspace(0.0, 1.0, 21):
        q = q_s + s * delta
        B = pin.crba(robot.model, data, q)
        B = np.triu(B) + np.triu(B, 1).T
        J = kinematics.analytical_jacobian(robot, q)
        B_A = np.linalg.inv(J @ np.linalg.solve(B, J.T))
        lam_P = max(lam_P, np.linalg.eigvalsh(0.5 * (B_A[:3, :3] + B_A[:3, :3].T))[-1])
        lam_O = max(lam_O, np.linalg.eigvalsh(0.5 * (B_A[3:, 3:] + B_A[3:, 3:].T))[-1])
    lam = np.repeat([lam_P, lam_O], 3)
    omega = derived_task.ARM_OMEGA
    np.testing.assert_allclose(config.Kp, lam * omega**2, rtol=1e-9)
    np.testing.assert_allclose(config.Kd, 2 * np.sqrt(lam * omega**2 * lam), rtol=1e-9)
    J_0 = kinematics.analytical_jacobian(robot, q_s)
    error = wrap_angles(np.asarray(config.x_d) - _pose(robot, q_s))
    demand = np.abs(J_0.T @ (np.asarray(config.Kp) * error))
    room = 0.6 * (np.asarray(setup["effort_limit"], dtype=float) - np.asarray(setup["g_max"]))
    assert np.all(demand <= room + 1e-9)
    assert 0.01 <= setup["task"]["step_fraction"] <= 1.0


@pytest.mark.parametrize("arm", ARMS)
def test_operational_pd_rests_at_the_set_point(runs, robots, arm):
    robot = robots[arm]
    result = runs[arm, "operational_pd_gravity"]
    x_d = np.asarray(result.config.x_d)
    error = wrap_angles(x_d - _pose(robot, _rest(result)))
    assert np.abs(error).max() < 1e-4
    assert np.abs(x_d[:3] - result.sim.x[0]).max() > 1e-3  # it did move


@pytest.mark.parametrize("arm", ["ur5"])  # the Panda's rest is near-singular (μ < μ_0: damped)
def test_operational_pd_without_gravity_sags_by_the_dynamically_consistent_g_A(runs, robots, arm):
    """At rest J_Aᵀ K_P x̃ (+ the null-space posture term) = g(q*), so K_P x̃ = J_A^{#T} g
    where J_A^# is undamped (checked: δ² = 0 at the rest)."""
    robot = robots[arm]
    result = runs[arm, "operational_pd_no_gravity"]
    assert result.arrays["task_damping"][-100:].max() == 0.0
    q = _rest(result)
    Kp = np.asarray(result.summary()["controller"]["Kp"])
    data = robot.model.createData()
    g = pin.computeGeneralizedGravity(robot.model, data, q)
    B = pin.crba(robot.model, data, q)
    B = np.triu(B) + np.triu(B, 1).T
    J = kinematics.analytical_jacobian(robot, q)
    B_inv_JT = np.linalg.solve(B, J.T)
    g_A = np.linalg.solve(J @ B_inv_JT, B_inv_JT.T @ g)
    error = wrap_angles(np.asarray(result.config.x_d) - _pose(robot, q))
    np.testing.assert_allclose(Kp @ error, g_A, atol=1e-3 * np.abs(g_A).max())
    assert np.abs(error[:3]).max() > 1e-3  # gravity does pull it off x_d


def _plane(result):
    env = result.summary()["environment"]
    n = np.asarray(env["normal"]) / np.linalg.norm(env["normal"])
    return n, env["stiffness"], np.asarray(env["rest_position"])


@pytest.mark.parametrize("arm", ARMS)
@pytest.mark.parametrize("name", CONTACT + FREE)
def test_interaction_rests_on_the_spring_balance(runs, robots, arm, name):
    """Compliance, impedance, admittance: K_P,pos (x_d − x_e) = K n nᵀ (x_e − x_r) at rest
    along n (K_Pt for admittance), x_e = x_d across n and in orientation; free: x_e = x_d."""
    robot, result = robots[arm], runs[arm, name]
    controller = result.summary()["controller"]
    Kp = np.asarray(controller["Kpt" if name.startswith("admittance") else "Kp"])[:3, :3]
    n, K, x_r = _plane(result)
    if name.startswith("compliance"):
        x_d = np.asarray(result.config.x_d)
    else:
        x_d = np.asarray(result.config.waypoints[-1])
    k_n = n @ Kp @ n
    balance = (k_n * (n @ x_d[:3]) + K * (n @ x_r)) / (k_n + K)
    along = balance if name in CONTACT else n @ x_d[:3]
    x_e = _pose(robot, _rest(result))
    assert abs(n @ x_e[:3] - along) < 1e-5
    across = (np.eye(3) - np.outer(n, n)) @ (x_e[:3] - x_d[:3])
    assert np.abs(across).max() < 1e-5
    assert np.abs(wrap_angles(x_e[3:] - x_d[3:])).max() < 1e-4
    force = result.sim.h_e[-100:].mean(axis=0) @ n
    if name in CONTACT:
        assert force > 0.1  # the plane lies across the path: there is contact
        assert abs(force - K * (along - n @ x_r)) < 1e-3 * force
    else:
        assert np.all(result.sim.h_e == 0.0)


@pytest.mark.parametrize("arm", ARMS)
@pytest.mark.parametrize("name", ["force_control", "parallel_force_position"])
def test_force_control_reaches_the_desired_force(runs, robots, arm, name):
    """f_e → f_d along n, nᵀ x_e → nᵀ x_r + f_d / K; §15 holds x_d across n, both hold the
    start orientation."""
    robot, result = robots[arm], runs[arm, name]
    n, K, x_r = _plane(result)
    f_d = result.config.f_d
    assert f_d > 0.1
    f_e = result.sim.h_e[-100:].mean(axis=0)
    np.testing.assert_allclose(f_e, f_d * n, atol=1e-3 * f_d)
    x_e = _pose(robot, _rest(result))
    assert abs(n @ x_e[:3] - (n @ x_r + f_d / K)) < 1e-6
    x_0 = _pose(robot, result.sim.q[0])
    assert np.abs(wrap_angles(x_e[3:] - x_0[3:])).max() < 1e-4
    if name == "parallel_force_position":
        x_d = np.asarray(result.config.x_d)
        across = (np.eye(3) - np.outer(n, n)) @ (x_e[:3] - x_d[:3])
        assert np.abs(across).max() < 1e-5


@pytest.mark.parametrize("arm", ARMS)
def test_operational_inverse_dynamics_tracks_up_to_sampling(runs, arm):
    """Started on the reference with the exact model, ẍ̃ + K_D ẋ̃ + K_P x̃ = 0 leaves only the
    1 ms sampling: the error stays below 1e-3 of the reference's excursion."""
    result = runs[arm, "operational_inverse_dynamics"]
    signals = result.sim.signals
    excursion = np.abs(signals["x_d"] - signals["x_d"][0]).max()
    assert excursion > 1e-3
    assert np.abs(signals["x_d"] - result.sim.x).max() < 1e-3 * excursion
    angles = np.abs(result.metrics["max_abs_orientation_error"]).max()
    assert angles < 1e-3 * np.abs(signals["phi_d"] - signals["phi_d"][0]).max()


@pytest.mark.parametrize("arm", ARMS)
def test_equations_of_motion_in_the_log(runs, robots, arm):
    """B q̈ + n = τ − J_Pᵀ h_e at rows in free motion and in contact (semi-implicit Euler)."""
    robot, sim = robots[arm], runs[arm, "impedance_contact"].sim
    contact = np.flatnonzero(np.linalg.norm(sim.h_e, axis=1) > 0)
    assert contact.size > 100
    assert_equations_of_motion(robot, sim, (5, contact[10], contact[contact.size // 2]))


@pytest.mark.parametrize(
    ("arm_experiment", "family"),
    [
        ("ur5_operational_inverse_dynamics", "operational_inverse_dynamics"),
        ("panda_operational_inverse_dynamics", "operational_inverse_dynamics"),
        ("ur5_impedance_contact", "impedance_contact"),
        ("panda_force_control", "force_control"),
    ],
)
def test_arm_experiments_are_instances_of_the_families(arm_experiment, family):
    """The ur5_*/panda_* configuration is the family's pose configuration (its derived set-up
    one of the same class), and both run through one runner (the class's ``run``)."""
    own = experiments.config(arm_experiment)
    arm = experiments.home_robot(arm_experiment)
    on_arm = experiments.config(family, robot=arm)
    assert type(on_arm) is type(own)
    assert on_arm.robot == arm and not own.robot


def test_a_path_through_a_singularity_is_refused(robots):
    """The UR5's wrist is singular at q5 = 0: a start there is refused, with the reason."""
    robot = robots["ur5"]
    joint = derived.derive(robot, "ur5")
    q_start = joint.q_start.copy()
    q_start[4] = 0.0
    with pytest.raises(ExperimentError, match=r"kinematic singularity.*mu_min"):
        derived_task.derive_pose(robot, dataclasses.replace(joint, q_start=q_start))


@pytest.mark.parametrize("arm", ARMS)
def test_the_report_verdicts_of_the_pose_runs_pass(runs, arm):
    """``ppp-pin report --robot ARM``'s checks of every family's run (steady state from the
    recorded gains, equations of motion in the log) pass: on the Panda the no-gravity PD rests
    where J_A^T Kp x~ plus the posture term, with J_A# damped near the singularity, is g."""
    from ppp_pin.checks import experiment_checks

    checks = experiment_checks({name: runs[(arm, name)] for name in FAMILIES})
    steady = {check.id.split("/")[1] for check in checks if not check.id.startswith("eom/")}
    assert steady == set(FAMILIES)
    forces = [check for check in checks if check.printed == "n^T f_d"]
    assert {check.id.split("/")[1] for check in forces} == {
        "force_control", "parallel_force_position",
    }  # fmt: skip
    failed = [
        (check.id, check.deviation, check.tolerance) for check in checks if check.status != "pass"
    ]
    assert not failed


@pytest.mark.parametrize("arm", ARMS)
def test_the_step_is_the_largest_that_fits_the_effort_room(robots, arm):
    """κ is the largest of 1, 0.8, 0.8², ... whose initial PD demand fits the room: at κ/0.8
    (unless κ = 1) some joint asks more than 0.6 (τ_max − ĝ); the spline's middle way point is
    FK(q_s + κΔ/2)."""
    robot = robots[arm]
    config = experiments.config("operational_pd_gravity", robot=robot)
    setup, task = config.setup, config.setup["task"]
    q_s, delta, kappa = (np.asarray(setup["q_start"]), np.asarray(setup["delta"]),
                         task["step_fraction"])  # fmt: skip
    room = 0.6 * (np.asarray(setup["effort_limit"], dtype=float) - np.asarray(setup["g_max"]))

    def demand(fraction: float) -> np.ndarray:
        error = wrap_angles(_pose(robot, q_s + fraction * delta) - _pose(robot, q_s))
        return np.abs(
            kinematics.analytical_jacobian(robot, q_s).T @ (np.asarray(config.Kp) * error)
        )

    assert np.all(demand(kappa) <= room + 1e-9)
    if kappa < 1.0:
        assert np.any(demand(kappa / 0.8) > room)
    spline = experiments.config("operational_inverse_dynamics", robot=robot)
    middle = _pose(robot, q_s + 0.5 * kappa * delta)
    np.testing.assert_allclose(wrap_angles(np.asarray(spline.waypoints[0]) - middle), 0, atol=1e-9)


@pytest.mark.parametrize("arm", ARMS)
def test_the_no_gravity_variant_stiffens_by_the_sag_rule(robots, arm):
    """c = min(3, max(1, s_P / (|Δx_P| / 4), s_O / (|Δφ| / 4))) from the recorded sag bounds
    and step; the variant's gains are c K_P and √c K_D of the nominal ones (and c K_null)."""
    nominal = experiments.config("operational_pd_gravity", robot=robots[arm])
    plain = experiments.config("operational_pd_no_gravity", robot=robots[arm])
    task = plain.setup["task"]
    x_0, x_d = np.asarray(task["x_0"]), np.asarray(task["x_d"])
    s_P, s_O = task["no_gravity_sag_bound"]
    need = max(
        s_P / (np.linalg.norm(x_d[:3] - x_0[:3]) / 4), s_O / (np.linalg.norm(x_d[3:] - x_0[3:]) / 4)
    )
    c = min(derived_task.MAX_STIFFENING, max(1.0, need))
    assert task["no_gravity_stiffening"] == pytest.approx(c, rel=1e-12)
    np.testing.assert_allclose(plain.Kp, c * np.asarray(nominal.Kp), rtol=1e-12)
    np.testing.assert_allclose(plain.Kd, np.sqrt(c) * np.asarray(nominal.Kd), rtol=1e-12)
    if nominal.q_posture is not None:
        assert plain.K_null == pytest.approx(c * nominal.K_null, rel=1e-12)
