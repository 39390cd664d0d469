"""The closed-loop analysis on other robots (issue 14 item 1: ``ppp-pin analyze --robot R``).

Each check recomputes the theory here, with numpy from Pinocchio's B (CRBA), g (generalized
gravity) and the forward kinematics, the Jacobians by finite differences, and the gains the
derived set-up records; or compares the linear prediction with a simulation of the same
set-up (the simulator does not use the linearisation). No number is copied from a run.
"""

from __future__ import annotations

import json

import numpy as np
import pinocchio as pin
import pytest

from ppp_pin import analysis, experiments
from ppp_pin.cli import main
from ppp_pin.errors import ExperimentError
from ppp_pin.robots import resolve_robot

STEP = 1e-6  # central differences [m or rad]


@pytest.fixture(scope="module")
def robots() -> dict:
    return {name: resolve_robot(name) for name in ("link1dof", "rrp", "rpr", "ur5", "panda")}


def _gravity(robot, q: np.ndarray) -> np.ndarray:
    return np.asarray(pin.computeGeneralizedGravity(robot.model, robot.model.createData(), q))


def _mass(robot, q: np.ndarray) -> np.ndarray:
    B = pin.crba(robot.model, robot.model.createData(), q)
    return np.triu(B) + np.triu(B, 1).T


def _fd(function, q: np.ndarray) -> np.ndarray:
    """∂function/∂q by central differences."""
    columns = []
    for i in range(q.size):
        e = np.zeros(q.size)
        e[i] = STEP
        columns.append((function(q + e) - function(q - e)) / (2 * STEP))
    return np.column_stack(columns)


def _position(robot, q: np.ndarray) -> np.ndarray:
    data = robot.model.createData()
    pin.framesForwardKinematics(robot.model, data, q)
    return np.array(data.oMf[robot.ee_frame_id].translation)


def _quadratic_roots(B: np.ndarray, D: np.ndarray, K: np.ndarray) -> np.ndarray:
    """The roots s of det(B s² + D s + K) = 0 (2 nv of them): the companion matrix's eigenvalues."""
    nv = B.shape[0]
    companion = np.block(
        [[np.zeros((nv, nv)), np.eye(nv)], [-np.linalg.solve(B, K), -np.linalg.solve(B, D)]]
    )
    return np.linalg.eigvals(companion)


def _assert_same_roots(found: np.ndarray, expected: np.ndarray, B, D, K, rtol: float) -> None:
    """Same multiset of eigenvalues (each matched to its nearest), and every found one a root
    of det(B s² + D s + K): the smallest singular value vanishes against the matrix's size."""
    found, expected = np.asarray(found), list(np.asarray(expected))
    assert len(found) == len(expected)
    for value in found:
        gaps = [abs(value - other) for other in expected]
        nearest = int(np.argmin(gaps))
        assert gaps[nearest] <= rtol * max(1.0, abs(value)), (value, expected)
        expected.pop(nearest)
        P = B * value**2 + D * value + K
        size = sum(np.linalg.norm(M, 2) * abs(value) ** k for k, M in enumerate((K, D, B)))
        assert np.linalg.svd(P, compute_uv=False)[-1] <= rtol * size, value


def _diag(gain) -> np.ndarray:
    gain = np.asarray(gain, dtype=float)
    return gain if gain.ndim == 2 else np.diag(np.broadcast_to(gain, (gain.size,)))


def _damping(robot) -> np.ndarray:
    return np.diag(np.asarray(robot.model.damping, dtype=float))


@pytest.mark.parametrize("robot_name", ["link1dof", "rrp", "rpr", "ur5", "panda"])
def test_joint_pd_eigenvalues_on_a_robot(robots, robot_name):
    """Joint PD + gravity compensation at q* = q_d: B(q_d) s² + (K_d + F_v) s + K_p, the
    gains of the derived set-up (setup.joint_Kp, joint_Kd) and the URDF damping F_v."""
    robot = robots[robot_name]
    config = experiments.config("joint_pd_gravity", robot=robot_name)
    found = analysis.analyze("joint_pd_gravity", robot=robot_name)
    q_d = np.asarray(config.setup["q_target"])
    np.testing.assert_allclose(found.equilibrium["q"], q_d, atol=1e-12)
    Kp, Kd = np.diag(config.setup["joint_Kp"]), np.diag(config.setup["joint_Kd"])
    np.testing.assert_allclose(found.loop.law.Kp, Kp)  # the analysis's law has the derived gains
    B, D = _mass(robot, q_d), Kd + _damping(robot)
    _assert_same_roots(found.eigenvalues, _quadratic_roots(B, D, Kp), B, D, Kp, 1e-6)


@pytest.mark.parametrize("robot_name", ["link1dof", "rrp", "rpr", "ur5", "panda"])
def test_joint_pd_without_gravity_compensation_on_a_robot(robots, robot_name):
    """No gravity compensation: q* solves K_p (q_d − q*) = g(q*) (found here by Newton with a
    finite-difference Jacobian), and the loop there is B s² + (K_d + F_v) s + K_p + ∂g/∂q."""
    robot = robots[robot_name]
    config = experiments.config("joint_pd_no_gravity", robot=robot_name)
    Kp, Kd = _diag(config.Kp), _diag(config.Kd)
    q_d = np.asarray(config.q_d)
    q = q_d.copy()
    for _ in range(30):
        residual = Kp @ (q_d - q) - _gravity(robot, q)
        q = q - np.linalg.solve(-Kp - _fd(lambda x: _gravity(robot, x), q), residual)
    assert np.abs(Kp @ (q_d - q) - _gravity(robot, q)).max() < 1e-9
    found = analysis.analyze("joint_pd_no_gravity", robot=robot_name)
    np.testing.assert_allclose(found.equilibrium["q"], q, atol=1e-9)
    assert np.abs(q - q_d).max() > 1e-6  # the sag is there: the test tells the two cases apart
    B, D = _mass(robot, q), Kd + _damping(robot)
    K = Kp + _fd(lambda x: _gravity(robot, x), q)
    _assert_same_roots(found.eigenvalues, _quadratic_roots(B, D, K), B, D, K, 1e-6)


@pytest.mark.parametrize("robot_name", ["rrp", "ur5"])
def test_joint_inverse_dynamics_error_dynamics_on_a_robot(robots, robot_name):
    """Inverse dynamics with the exact model (damping compensated): every joint obeys
    ë + K_d ė + K_p e = 0, so the eigenvalues are the roots of s² + K_d s + K_p, nv times."""
    config = experiments.config("joint_inverse_dynamics", robot=robot_name)
    found = analysis.analyze("joint_inverse_dynamics", robot=robot_name)
    nv = robots[robot_name].nv
    roots = np.roots([1.0, float(config.Kd), float(config.Kp)])
    eye = np.eye(nv)
    _assert_same_roots(
        found.eigenvalues, np.repeat(roots, nv), eye, config.Kd * eye, config.Kp * eye, 1e-4
    )  # a double root (ζ = 1) is defective: its numerical eigenvalues split by ~sqrt(eps)


@pytest.mark.parametrize("robot_name", ["link1dof", "rrp", "rpr", "ur5", "panda"])
def test_adaptive_loop_on_a_robot(robots, robot_name):
    """Slotine–Li with θ̂ = θ at q_d (the centre of the sinusoid): τ = B q̈_r + C q̇_r + g
    + K_D σ (Pinocchio's regressor has no damping) linearises to
    B s² + (B Λ + K_D + F_v) s + K_D Λ."""
    robot = robots[robot_name]
    config = experiments.config("adaptive_ppp", robot=robot_name)
    found = analysis.analyze("adaptive_ppp", robot=robot_name)
    q_d = np.asarray(config.offset)
    np.testing.assert_allclose(found.equilibrium["q"], q_d, atol=1e-9)
    Lambda, KD = _diag(config.Lambda) * np.eye(robot.nv), _diag(config.KD)
    B = _mass(robot, q_d)
    D, K = B @ Lambda + KD + _damping(robot), KD @ Lambda
    _assert_same_roots(found.eigenvalues, _quadratic_roots(B, D, K), B, D, K, 1e-6)


@pytest.mark.parametrize(
    ("robot_name", "name"),
    [("rrp", "operational_pd_gravity"), ("rpr", "operational_pd_gravity"),
     ("rpr", "compliance_free")],
)  # fmt: skip
def test_operational_pd_eigenvalues_on_a_robot(robots, robot_name, name):
    """Task PD + gravity compensation at x_d = FK(q_d) (the derived target, so q* = q_d):
    B s² + (J_Pᵀ K_D J_P + F_v) s + J_Pᵀ K_P J_P with J_P by differences of the FK."""
    robot = robots[robot_name]
    config = experiments.config(name, robot=robot_name)
    found = analysis.analyze(name, robot=robot_name)
    q = np.asarray(config.setup["q_target"])
    np.testing.assert_allclose(_position(robot, q), config.x_d, atol=1e-12)
    np.testing.assert_allclose(found.equilibrium["q"], q, atol=1e-8)
    J = _fd(lambda x: _position(robot, x), q)
    KP, KD = _diag(config.Kp) * np.eye(3), _diag(config.Kd) * np.eye(3)
    B, D, K = _mass(robot, q), J.T @ KD @ J + _damping(robot), J.T @ KP @ J
    _assert_same_roots(found.eigenvalues, _quadratic_roots(B, D, K), B, D, K, 1e-6)


@pytest.mark.parametrize(
    ("robot_name", "name"),
    [("link1dof", "joint_pd_no_gravity"), ("rrp", "joint_pd_no_gravity"),
     ("rpr", "joint_pd_gravity"), ("ur5", "joint_pd_gravity"), ("panda", "joint_pd_gravity")],
)  # fmt: skip
def test_linear_prediction_beside_the_simulation(robots, robot_name, name):
    """Starts a tenth and a twentieth of the derived step away from the equilibrium q*: the
    simulated q(t) and the sampled linear loop's response Φᵏ (X0 − X*) differ by the neglected
    second-order terms, so halving the step divides their largest gap by about 4 (by 2 if the
    linear loop were wrong to first order); each run ends at q* and compare() agrees."""
    q_star = analysis.analyze(name, robot=robot_name).equilibrium["q"]
    q_s = np.asarray(experiments.config(name, robot=robot_name).q_start)
    nv = robots[robot_name].nv
    gaps = []
    for fraction in (0.1, 0.05):
        start = (q_star + fraction * (q_s - q_star)).tolist()
        found = analysis.analyze(name, robot=robot_name, q_start=start)
        run = experiments.run(name, robot=robot_name, q_start=start)
        np.testing.assert_allclose(found.equilibrium["q"], q_star, atol=1e-12)
        predicted = found.predicted["state"][:, :nv] + q_star
        assert predicted.shape == run.sim.q.shape
        step = np.abs(run.sim.q[0] - q_star).max()
        gaps.append(np.abs(predicted - run.sim.q).max())
        assert gaps[-1] <= 0.02 * step
        assert np.abs(run.sim.q[-1] - q_star).max() <= 1e-4 * step
        assert analysis.compare(found, run).verdict == "agrees"
    assert 3.0 < gaps[0] / gaps[1] < 5.0


def test_mismatched_model_equilibrium_on_a_robot(robots):
    """Inverse dynamics with the law's masses × 0.8: at rest B̂ K_p (q_d − q*) = g(q*) − ĝ(q*)
    with B̂ = 0.8 B, ĝ = 0.8 g (masses, first moments and inertias all scaled); the run ends
    there."""
    robot = robots["rpr"]
    found = analysis.analyze("joint_inverse_dynamics_mismatch", robot="rpr")
    config = experiments.config("joint_inverse_dynamics_mismatch", robot="rpr")
    q = found.equilibrium["q"]
    q_d = np.asarray(config.waypoints[-1])
    scale = config.mass_scale
    lhs = scale * _mass(robot, q) @ (config.Kp * (q_d - q))
    np.testing.assert_allclose(lhs, (1 - scale) * _gravity(robot, q), atol=1e-9)
    run = experiments.run("joint_inverse_dynamics_mismatch", robot="rpr", duration=6.0)
    np.testing.assert_allclose(run.sim.q[-1], q, atol=1e-6)


def _zyz(robot, q: np.ndarray) -> np.ndarray:
    """(p, φ, θ, ψ) of the end effector: FK of a fresh data, ZYZ angles with sin θ > 0
    (Siciliano eq. 2.19)."""
    data = robot.model.createData()
    pin.framesForwardKinematics(robot.model, data, q)
    placement = data.oMf[robot.ee_frame_id]
    R = placement.rotation
    angles = [
        np.arctan2(R[1, 2], R[0, 2]),
        np.arctan2(np.hypot(R[0, 2], R[1, 2]), R[2, 2]),
        np.arctan2(R[2, 1], -R[2, 0]),
    ]
    return np.concatenate([placement.translation, angles])


def test_pose_pd_eigenvalues_on_the_ur5(robots):
    """§9 on the UR5's pose task, g compensated: at rest x_e = x_d (so q* = the derived
    q_target), and the loop is B s² + (J_Aᵀ K_D J_A + F_v) s + J_Aᵀ K_P J_A with J_A the
    differences of the ZYZ pose (the K_P x̃ ∂J_Aᵀ/∂q term vanishes with x̃ = 0)."""
    robot = robots["ur5"]
    config = experiments.config("operational_pd_gravity", robot="ur5")
    found = analysis.analyze("operational_pd_gravity", robot="ur5")
    q = np.asarray(config.setup["task"]["q_target_task"])
    np.testing.assert_allclose(_zyz(robot, q), config.x_d, atol=1e-9)
    np.testing.assert_allclose(found.equilibrium["q"], q, atol=1e-7)
    J = _fd(lambda x: _zyz(robot, x), q)
    KP, KD = np.diag(config.Kp), np.diag(config.Kd)
    B, D, K = _mass(robot, q), J.T @ KD @ J + _damping(robot), J.T @ KP @ J
    _assert_same_roots(found.eigenvalues, _quadratic_roots(B, D, K), B, D, K, 1e-6)


@pytest.mark.parametrize("robot_name", ["ur5", "panda"])
def test_pose_compliance_rest_on_an_arm(robots, robot_name):
    """§11 on an arm: at rest the orientation is φ_d and, along the plane's normal n, the
    springs K_P and K in series: nᵀx_e = (k nᵀx_d + K nᵀx_r) / (k + K), k = nᵀ K_P n."""
    config = experiments.config("compliance_contact", robot=robot_name)
    found = analysis.analyze("compliance_contact", robot=robot_name)
    pose = _zyz(robots[robot_name], found.equilibrium["q"])
    n, K = np.asarray(config.normal), config.stiffness
    k = n @ np.diag(config.Kp[:3]) @ n
    expected = (k * n @ config.x_d[:3] + K * n @ config.rest_position) / (k + K)
    assert abs(n @ pose[:3] - expected) < 1e-6
    np.testing.assert_allclose(pose[3:], config.x_d[3:], atol=1e-6)
    run = experiments.run("compliance_contact", robot=robot_name)
    assert abs(n @ run.sim.x[-1] - expected) < 1e-3 * abs(n @ (config.x_d[:3] - run.sim.x[0]))


def test_families_that_do_not_fit_say_why(robots):
    with pytest.raises(ExperimentError, match=r"m = nv = 3.*nv >= 6.*nv = 1"):
        analysis.analyze("operational_pd_gravity", robot="link1dof")
    with pytest.raises(ExperimentError, match="runs on the ur5 only"):
        analysis.analyze("ur5_impedance_contact", robot="rrp")


def test_report_setup_unchanged_by_the_robot_option():
    plain, named = (
        analysis.analyze("joint_pd_gravity"),
        analysis.analyze("joint_pd_gravity", robot="ppp"),
    )
    np.testing.assert_array_equal(plain.A, named.A)
    assert (
        analysis.analyze("adaptive_1dof", robot="link1dof").to_dict()
        == analysis.analyze("adaptive_1dof").to_dict()
    )
    derived = analysis.analyze("joint_pd_gravity", robot="ppp", derive=True)
    assert not np.allclose(derived.equilibrium["q"], plain.equilibrium["q"])


def test_cli_analyze_on_a_robot(robots, capsys):
    assert main(["analyze", "adaptive_ppp", "--robot", "rpr", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    expected = analysis.analyze("adaptive_ppp", robot="rpr")
    np.testing.assert_allclose(np.asarray(data["A"]), expected.A)
    assert data["state"][:3] == ["q:q1", "q:d2", "q:q3"]
    assert main(["analyze", "joint_pd_gravity", "--robot", "rrp", "--compare"]) == 0
    assert "vs run:" in capsys.readouterr().out
    assert main(["analyze", "compliance_contact", "--robot", "link1dof"]) == 2
    assert "m = nv = 3" in capsys.readouterr().err
    assert main(["analyze", "joint_pd_gravity", "--robot", "rrp", "--ee", "nosuch"]) == 2
    assert "no frame 'nosuch'" in capsys.readouterr().err
    assert main(["analyze", "joint_pd_gravity", "--robot", "nosuchrobot"]) == 2
    assert "not a built-in robot" in capsys.readouterr().err


def test_the_theory_beside_a_run_on_a_robot(tmp_path, capsys):
    """`ppp-pin run --robot R` and `report --robot R` show the analysis of the same set-up."""
    from ppp_pin import theory

    run = experiments.run("joint_pd_gravity", robot="rrp")
    found = analysis.beside(run, choice={"robot": "rrp", "ee": None})
    expected = analysis.analyze("joint_pd_gravity", robot="rrp")
    np.testing.assert_array_equal(found.analysis.A, expected.A)
    assert found.comparison.summary() == analysis.compare(expected, run).summary()
    assert analysis.beside(run).comparison is None  # the robot is not known: no guess
    page = theory.html(run, choice={"robot": "rrp", "ee": None})
    assert "ppp-pin analyze joint_pd_gravity --robot rrp</code>" in page
    out = str(tmp_path / "out")
    assert main(["run", "joint_pd_gravity", "--robot", "rrp", "--out", out, "--no-plot"]) == 0
    assert f"theory: {found.comparison.summary()}" in capsys.readouterr().out


def test_pose_pd_without_compensation_on_the_ur5_rests_where_the_run_rests(robots):
    """The no-gravity pose PD on the UR5: its sag carries the run past the elbow singularity,
    so the rest is far from the target's IK branch; the analysis' equilibrium is where the run
    ends (the joint rest, not a 2π-shifted copy of it), and there the law's torque balances
    g(q*) (Pinocchio's), J_Aᵀ K_P x̃ = g."""
    robot = robots["ur5"]
    found = analysis.analyze("operational_pd_no_gravity", robot="ur5")
    run = experiments.run("operational_pd_no_gravity", robot="ur5")
    q = found.equilibrium["q"]
    assert found.equilibrium["residual"] < 1e-9
    np.testing.assert_allclose(q, run.sim.q[-1], atol=1e-6)
    assert np.all(q >= robot.q_lower) and np.all(q <= robot.q_upper)
    config = run.config
    J = _fd(lambda x: _zyz(robot, x), q)
    error = np.asarray(config.x_d) - _zyz(robot, q)
    error[3:] = (error[3:] + np.pi) % (2 * np.pi) - np.pi
    np.testing.assert_allclose(J.T @ (np.asarray(config.Kp) * error), _gravity(robot, q), atol=1e-5)


def test_analyze_refuses_what_the_run_refuses():
    """A pose set point at the ZYZ singularity (θ = 0) is refused by the analysis as by the run."""
    singular = (0.1, 0.2, 0.3, 0.0, 0.0, 0.0)
    with pytest.raises(ExperimentError, match="min_sin_theta"):
        experiments.run("operational_pd_gravity", robot="ur5", x_d=singular)
    with pytest.raises(ExperimentError, match="min_sin_theta"):
        analysis.analyze("operational_pd_gravity", robot="ur5", x_d=singular)
