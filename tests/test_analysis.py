"""Closed-loop analysis (issue 15): closed forms from the recorded gains, finite differences,
simulations. No expected number here comes from the analysis itself."""

from __future__ import annotations

import json

import numpy as np
import pytest

from ppp_pin import analysis, dynamics, experiments, load_robot
from ppp_pin.control.interaction import Admittance, ForceControl, Impedance
from ppp_pin.control.joint import JointInverseDynamics, JointPD
from ppp_pin.control.operational import OperationalInverseDynamics, OperationalPD
from ppp_pin.errors import InvalidArgumentError, SimulationError
from ppp_pin.experiments.arms import load_arm
from ppp_pin.state import RobotState

UNSATURATED = {"torque_limit": 1e9}


def _sorted(values):
    values = np.asarray(values, dtype=complex)
    return values[np.lexsort((values.imag, values.real))]


def test_joint_pd_eigenvalues_are_the_roots_per_joint():
    config = experiments.config("joint_pd_gravity")
    robot = load_robot()
    B = dynamics.mass_matrix(robot, np.asarray(config.q_d))
    Kp = np.diag(np.broadcast_to(config.Kp, 3))
    Kd = np.diag(np.broadcast_to(config.Kd, 3))
    expected = np.concatenate([np.roots([B[i, i], Kd[i, i], Kp[i, i]]) for i in range(3)])
    result = analysis.analyze("joint_pd_gravity")
    np.testing.assert_allclose(_sorted(result.eigenvalues), _sorted(expected), rtol=1e-9)
    assert result.equilibrium["q"] == pytest.approx(list(config.q_d), abs=1e-12)


def test_compliance_in_contact_eigenvalues_are_the_roots_per_task_axis():
    config = experiments.config("compliance_contact")
    robot = load_robot()
    n, K = np.asarray(config.normal), config.stiffness
    result = analysis.analyze("compliance_contact")
    q_star = result.equilibrium["q"]
    B_A = dynamics.operational_space(robot, q_star, np.zeros(3)).B_A
    expected = np.concatenate(
        [np.roots([B_A[i, i], config.Kd, config.Kp + K * n[i] ** 2]) for i in range(3)]
    )
    np.testing.assert_allclose(_sorted(result.eigenvalues), _sorted(expected), rtol=1e-9)
    # The springs in series along n, across n x_e = x_d.
    x_r = np.asarray(config.rest_position)
    y = (config.Kp * config.x_d[1] + K * x_r[1]) / (config.Kp + K)
    assert result.equilibrium["x_e"] == pytest.approx([config.x_d[0], y, config.x_d[2]])


def test_force_control_poles_are_the_third_order_polynomial_along_n():
    config = experiments.config("force_control")
    K = config.stiffness
    result = analysis.analyze("force_control")
    m3 = dynamics.operational_space(load_robot(), result.equilibrium["q"], np.zeros(3)).B_A[1, 1]
    # inner loop exact: the plant's mass along y is replaced by M_d
    cubic = np.roots(
        [config.Md, config.Kd, config.Kp * (1 + config.Kf * K), config.Kp * config.Ki * K]
    )
    for root in cubic:
        assert np.min(np.abs(result.eigenvalues - root)) < 1e-6 * abs(root)
    assert m3 > 0
    assert result.equilibrium["force"][1] == pytest.approx(config.f_d[1])
    # The outer loop along y with the inner loop exact: x_F -> x_e is K_P/(M_d s² + K_D s + K_P)
    # and f_e = K x_e, so L(s) = (K_F s + K_I) K K_P / (s (M_d s² + K_D s + K_P)).
    import control

    L = control.tf(
        [config.Kf * K * config.Kp, config.Ki * K * config.Kp],
        [config.Md, config.Kd, config.Kp, 0.0],
    )
    _, phase_margin, _, crossover = control.margin(L)
    margin = result.force_loop_margin
    assert margin["phase_margin_deg"] == pytest.approx(phase_margin, rel=1e-6)
    assert margin["gain_crossover_rad_s"] == pytest.approx(crossover, rel=1e-6)


def test_admittance_in_contact_poles_along_the_normal():
    """Σ_t with the environment, M_t s² + K_Dt s + K_Pt + K, and the motion loop
    s² + K_D s + K_P (exact inner loop) along y."""
    config = experiments.config("admittance_contact")
    result = analysis.analyze("admittance_contact")
    K = config.stiffness
    expected = np.concatenate(
        [
            np.roots([config.Mt, config.Kdt, config.Kpt + K]),
            np.roots([1.0, config.Kd, config.Kp]),
        ]
    )
    for root in expected:
        assert np.min(np.abs(result.eigenvalues - root)) < 1e-5 * abs(root)


def test_inverse_dynamics_error_dynamics():
    config = experiments.config("joint_inverse_dynamics")
    result = analysis.analyze("joint_inverse_dynamics")
    roots = np.roots([1.0, config.Kd, config.Kp])
    values = np.array([complex(*v) for v in result.equilibrium["error_dynamics"]["eigenvalues"]])
    assert values.size == 6
    for root in roots:
        assert np.sum(np.abs(values - root) < 1e-4) >= 3
    # with the exact model the loop at the set point has the same modes
    for value in values:
        assert np.min(np.abs(result.eigenvalues - value)) < 1e-4


def test_joint_pd_sine_frequency_response():
    """H_i(jw) = Kp / (Kp - b_i w² + j Kd w) per joint (gravity compensated: linear), and the
    run's steady amplitude over its last second is |H_i| A."""
    config = experiments.config("joint_pd_sine")
    robot = load_robot()
    b = np.diag(dynamics.mass_matrix(robot, np.zeros(3)))
    w = config.omega
    H = config.Kp / (config.Kp - b * w**2 + 1j * config.Kd * w)
    response = analysis.analyze("joint_pd_sine").equilibrium["frequency_response"]
    np.testing.assert_allclose(response["gain"], np.abs(H), rtol=1e-6)
    np.testing.assert_allclose(response["phase_rad"], np.angle(H), atol=1e-6)
    run = experiments.run("joint_pd_sine", torque_limit=1e9)
    last = run.sim.t > run.sim.t[-1] - 2 * np.pi / w
    amplitude = run.sim.q[last].max(axis=0)
    np.testing.assert_allclose(amplitude, np.abs(H) * np.asarray(config.amplitude), rtol=2e-3)


def test_admittance_controller_state_at_equilibrium():
    config = experiments.config("admittance_contact")
    result = analysis.analyze("admittance_contact")
    x_d = np.array([config.x_waypoints[-1], config.y_waypoints[-1], config.z_waypoints[-1]])
    K, x_r = config.stiffness, config.rest_position[1]
    y = (config.Kpt * x_d[1] + K * x_r) / (config.Kpt + K)
    assert result.equilibrium["x_e"][1] == pytest.approx(y)
    z = result.equilibrium["controller_state"][:3]  # z = x_d - x_t, x_t = x_e at rest
    assert z == pytest.approx(x_d - result.equilibrium["x_e"], abs=1e-9)


POSE_TASK = {
    "ur5_operational_inverse_dynamics",
    "ur5_impedance_contact",
    "panda_operational_inverse_dynamics",
    "panda_force_control",
}


@pytest.mark.parametrize("name", analysis.analysable())
def test_analytical_and_finite_difference_jacobians_agree(name):
    result = analysis.analyze(name)
    if name in POSE_TASK:  # no closed form for the ZYZ pose task: said, not hidden
        assert not result.jacobian_check["analytical"]
        assert (
            "pose" in result.jacobian_check["reason"]
            or "position task" in (result.jacobian_check["reason"])
        )
    else:
        assert result.jacobian_check["analytical"], result.jacobian_check
        assert result.jacobian_check["relative_difference"] < 1e-6
    assert result.equilibrium["residual"] < 1e-8
    keys = {
        "equilibrium",
        "A",
        "eigenvalues",
        "modes",
        "settling_time_2pct",
        "overshoot",
        "discrete_eigenvalues",
        "spectral_radius",
        "max_stable_dt",
        "jacobian_check",
        "valid",
        "notes",
    }
    data = json.loads(json.dumps(result.to_dict(), allow_nan=False))
    assert keys <= set(data)


def _arm_loops(robot, rng):
    nv = robot.nv
    q = robot.q_lower + (robot.q_upper - robot.q_lower) * rng.uniform(0.3, 0.7, nv)
    q_d = q + rng.uniform(-0.2, 0.2, nv)
    x_d = RobotState(robot, q).position + rng.uniform(-0.05, 0.05, 3)
    Kp, Kd = np.diag(rng.uniform(50, 200, nv)), np.diag(rng.uniform(5, 20, nv))
    laws = [
        (JointPD(model=robot, Kp=Kp, Kd=Kd), q_d),
        (JointPD(model=robot, Kp=Kp, Kd=Kd, gravity_compensation=False), q_d),
        (JointInverseDynamics(model=robot, Kp=Kp, Kd=Kd), q_d),
        (OperationalPD(model=robot, Kp=np.diag([300.0, 200, 100]), Kd=30.0), x_d),
        (OperationalPD(model=robot, Kp=400.0, Kd=20.0, gravity_compensation=False), x_d),
    ]
    return q, [analysis.ClosedLoop(robot, law, target, q) for law, target in laws]


@pytest.mark.parametrize("arm", ["ur5", "panda"])
def test_jacobians_agree_on_the_arms(arm):
    robot = load_arm(arm)
    rng = np.random.default_rng(15)
    for _ in range(2):
        q, loops = _arm_loops(robot, rng)
        for loop in loops:
            X = np.concatenate([q, np.zeros(robot.nv)])
            A_an = analysis.analytical_jacobian(loop, X)
            A_fd = analysis.numerical_jacobian(loop.field, X)
            scale = max(1.0, np.abs(A_an).max())
            assert np.abs(A_an - A_fd).max() / scale < 1e-6, type(loop.law).__name__


def test_jacobians_agree_on_the_ppp_away_from_equilibrium_in_contact():
    robot = load_robot()
    environment = experiments.config("impedance_contact").environment()
    q = np.array([0.05, 0.02, 0.05])  # y = 0.25 > y_r = 0.23: in contact
    x_d = np.array([0.28, 0.27, 0.26])
    laws = [
        (OperationalInverseDynamics(model=robot, Kp=400.0, Kd=40.0), {}),
        (Impedance(model=robot, Md=1.0, Kd=60.0, Kp=500.0), {}),
        (Admittance(model=robot, Mt=1.0, Kdt=60.0, Kpt=500.0, Kp=2500.0, Kd=100.0), {}),
        (
            ForceControl(model=robot, Md=1.0, Kd=120.0, Kp=900.0, Kf=0.005, Ki=0.1),
            {"f_d": np.array([0.0, 1.0, 0.0]), "x_I0": np.array([0.21, 0.24, 0.25])},
        ),
    ]
    for law, extra in laws:
        target = None if isinstance(law, ForceControl) else x_d
        loop = analysis.ClosedLoop(robot, law, target, q, environment, **extra)
        X = np.concatenate([q, np.zeros(robot.nv), 0.01 * np.ones(loop.nc)])
        A_an = analysis.analytical_jacobian(loop, X)
        A_fd = analysis.numerical_jacobian(loop.field, X)
        assert np.abs(A_an - A_fd).max() / max(1.0, np.abs(A_an).max()) < 1e-6


UNSATURATED_SET_POINTS = {
    "joint_pd_gravity": {},
    "joint_pd_no_gravity": {},
    "operational_pd_gravity": {},
    "operational_pd_no_gravity": {},
    "compliance_free": {},
    "compliance_contact": {"rest_position": (0.3, 0.19, 0.3)},  # in contact from the start
    "force_control": {"rest_position": (0.2, 0.1995, 0.2502)},
    "impedance_contact": {
        "rest_position": (0.2, 0.19, 0.2502),
        "times": (0.0, 1.0),
        "x_waypoints": (0.3, 0.3),
        "y_waypoints": (0.25, 0.25),
        "z_waypoints": (0.3, 0.3),
    },
}


@pytest.mark.parametrize("name", sorted(UNSATURATED_SET_POINTS))
def test_predicted_settling_matches_the_run_when_not_saturated(name):
    overrides = {**UNSATURATED, **UNSATURATED_SET_POINTS[name]}
    result = analysis.analyze(name, **overrides)
    assert result.valid, result.notes
    run = experiments.run(name, **overrides)
    comparison = analysis.compare(result, run)
    # the stated tolerance: 5 % of the prediction plus two steps, 2 points of overshoot
    assert comparison.measured_settling_time == pytest.approx(
        result.settling_time_2pct, rel=analysis.SETTLING_TOLERANCE, abs=2 * run.sim.settings.dt
    )
    assert abs(comparison.measured_overshoot - result.overshoot) <= analysis.OVERSHOOT_TOLERANCE
    assert comparison.verdict == "agrees"
    # the equilibrium against the run's own final state
    assert np.abs(run.sim.q[-1] - result.equilibrium["q"]).max() < 1e-5
    # The PPP's loop is linear here (constant B, J_P, g; a linear spring in contact), so the
    # sampled linear loop X_{k+1} = Phi X_k must reproduce the simulated run row by row:
    # this checks the discrete map's integration order, controller states included.
    measured = run.sim.q if name.startswith("joint") else run.sim.x
    predicted = comparison.equilibrium + result.predicted["error"]
    assert np.abs(measured - predicted).max() < 1e-8


@pytest.mark.parametrize(
    ("name", "reason"),
    [
        ("joint_pd_gravity", "saturation"),
        ("compliance_contact", "contact switching"),
        ("joint_inverse_dynamics", "time-varying"),
        ("adaptive_1dof", "theta_hat is frozen"),
        ("joint_pd_gravity", "joint limits"),
    ],
)
def test_invalid_predictions_say_why(name, reason):
    overrides = (
        {"joint_limits": "stop", "q_d": (0.1, 0.1, 0.19)} if reason == "joint limits" else {}
    )
    if reason == "joint limits":
        overrides["torque_limit"] = 1e9
        overrides["Kd"] = 20.0  # underdamped: d3 overshoots its 0.2 m limit
    result = analysis.analyze(name, **overrides)
    assert not result.valid
    assert any(reason in note for note in result.notes), result.notes


def _bounded(name, dt, steps):
    """Whether a run of ``steps`` steps dt [s] stays within 1 m of the start (the set points
    are 0.1-0.15 m away) without the simulator reporting a divergence."""
    overrides = {**UNSATURATED, "joint_limits": "record"}
    try:
        run = experiments.run(name, dt=dt, duration=steps * dt, **overrides)
    except SimulationError:
        return False
    return bool(np.abs(run.sim.q - run.sim.q[0]).max() < 1.0)


@pytest.mark.parametrize("name", ["joint_pd_gravity", "operational_pd_gravity"])
def test_max_stable_dt_by_simulation(name):
    result = analysis.analyze(name, **UNSATURATED)
    dt_max = result.max_stable_dt
    assert dt_max is not None and 1e-3 < dt_max < 1.0
    assert _bounded(name, 0.9 * dt_max, 400)
    assert not _bounded(name, 1.2 * dt_max, 400)


@pytest.mark.parametrize("name", ["joint_inverse_dynamics", "joint_inverse_dynamics_mismatch"])
def test_max_stable_dt_closed_form_of_semi_implicit_euler(name):
    """Each joint under inverse dynamics is q'' = -a e - b e' (exact model: a = Kp, b = Kd;
    a law model scaled by s: a = s Kp, b = s Kd). Semi-implicit Euler's map has det = 1 - dt b
    and trace = 2 - dt b - dt² a; Jury's conditions give dt < 2/b and a dt² + 2 b dt < 4."""
    config = experiments.config(name)
    a, b = config.mass_scale * config.Kp, config.mass_scale * config.Kd
    expected = min(2.0 / b, (-b + np.sqrt(b**2 + 4.0 * a)) / a)
    assert analysis.analyze(name).max_stable_dt == pytest.approx(expected, rel=1e-5)


def test_discrete_map_matches_the_simulator_step():
    """Φ of the linear loop equals the simulator's one step, by finite differences of it."""
    from ppp_pin.sim import simulate

    loop = analysis.experiment_loop("joint_pd_gravity", **UNSATURATED)
    result = analysis.analyze_loop(loop)
    X_star = np.concatenate([result.equilibrium["q"], np.zeros(3)])
    law = loop.law

    def one_step(X):
        controller = experiments_controller(law, loop.set_point)
        sim = simulate(
            loop.robot,
            controller,
            X[:3],
            X[3:],
            duration=loop.dt,
            dt=loop.dt,
            torque_limit=1e9,
            joint_limits="record",
        )
        return np.concatenate([sim.q[-1], sim.dq[-1]])

    Phi = analysis.numerical_jacobian(one_step, X_star)
    np.testing.assert_allclose(Phi, analysis.discrete_map(loop, result.A, loop.dt), atol=1e-7)


@pytest.mark.parametrize("name", ["joint_pd_gravity", "operational_pd_gravity"])
def test_rk4_discrete_map_matches_the_simulator_step(name):
    """Under RK4 (the law's τ held over the step) Φ is the simulator's one step, by finite
    differences of it: the degree-4 polynomial of the plant with τ frozen plus the held τ's."""
    from ppp_pin.sim import simulate

    loop = analysis.experiment_loop(name, integrator="rk4", dt=0.01, **UNSATURATED)
    result = analysis.analyze_loop(loop)
    nv = loop.robot.nv
    X_star = np.concatenate([result.equilibrium["q"], np.zeros(nv)])
    tau_star = result.equilibrium["torque"]
    K = analysis.numerical_jacobian(loop.torque, X_star)

    def one_step(X):  # the plant under the linearised law's τ = τ* + K (X − X*), held
        tau = tau_star + K @ (X - X_star)
        sim = simulate(loop.robot, lambda t, q, dq, h: tau, X[:nv], X[nv:], duration=loop.dt,
                       dt=loop.dt, integrator="rk4", torque_limit=1e12, joint_limits="record")
        return np.concatenate([sim.q[-1], sim.dq[-1]])

    Phi = analysis.numerical_jacobian(one_step, X_star)
    np.testing.assert_allclose(Phi, analysis.rk4_discrete_map(loop, result.A, loop.dt, K,
                                                               X_star[:nv]), atol=1e-6)
    assert result.spectral_radius == pytest.approx(np.abs(np.linalg.eigvals(Phi)).max(),
                                                   rel=1e-6)


def experiments_controller(law, set_point):
    from ppp_pin.control.joint import JointTracking
    from ppp_pin.trajectory import Constant

    return JointTracking(law=law, reference=Constant(tuple(set_point)))


def test_pd_gains_place_the_modes():
    robot = load_robot()
    q = np.zeros(3)
    gains = analysis.pd_gains(robot, q, zeta=0.7, omega_n=12.0)
    B = dynamics.mass_matrix(robot, q)
    assert np.diag(gains.Kp) == pytest.approx(np.diag(B) * 144.0)
    assert np.diag(gains.Kd) == pytest.approx(np.diag(B) * 2 * 0.7 * 12.0)
    law = JointPD(model=robot, Kp=gains.Kp, Kd=gains.Kd)
    result = analysis.analyze_loop(analysis.ClosedLoop(robot, law, np.full(3, 0.05), q))
    expected = np.roots([1.0, 2 * 0.7 * 12.0, 144.0])
    for root in expected:
        assert np.sum(np.abs(result.eigenvalues - root) < 1e-8) == 3
    task = analysis.task_pd_gains(robot, q, zeta=1.0, omega_n=10.0)
    B_A = dynamics.operational_space(robot, q, np.zeros(3)).B_A
    assert np.diag(task.Kp) == pytest.approx(np.diag(B_A) * 100.0)
    with pytest.raises(InvalidArgumentError, match="omega_n"):
        analysis.pd_gains(robot, q, zeta=0.7, omega_n=-1.0)


def test_full_inertia_pd_gains_on_the_ur5():
    """Kp = B(q) w², Kd = 2 z w B(q) with the full, coupled B: every mode at (w, z) at q."""
    robot = load_arm("ur5")
    q = np.array([0.3, -1.3, 1.7, -0.4, 1.57, 0.0])
    gains = analysis.pd_gains(robot, q, zeta=0.5, omega_n=8.0, diagonal=False)
    law = JointPD(model=robot, Kp=gains.Kp, Kd=gains.Kd)
    result = analysis.analyze_loop(analysis.ClosedLoop(robot, law, q, q))
    for root in np.roots([1.0, 2 * 0.5 * 8.0, 64.0]):
        assert np.sum(np.abs(result.eigenvalues - root) < 1e-6) == 6


def test_state_space_static_gain_and_pole_plot():
    import control
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from ppp_pin.theory.plot import pole_plot

    result = analysis.analyze("joint_pd_gravity")
    system = result.state_space()
    assert isinstance(system, control.StateSpace)
    # with gravity compensated, q follows a constant q_d exactly: static gain I
    np.testing.assert_allclose(control.dcgain(system), np.eye(3), atol=1e-9)
    figure, axes = plt.subplots(1, 2)
    pole_plot(result, axes)
    assert len(axes[0].lines[0].get_xdata()) == len(result.eigenvalues)
    plt.close(figure)


def test_cli_analyze(capsys):
    from ppp_pin.cli import main

    assert main(["analyze", "impedance_contact", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["valid"] is False and data["eigenvalues"]
    assert main(["analyze", "joint_pd_gravity", "--set", "torque_limit=1e9", "--compare"]) == 0
    assert "verdict: agrees" in capsys.readouterr().out
    argv = ["analyze", "force_control", "--set", "torque_limit=1e9", "--compare", "--json"]
    assert main(argv) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["comparison"]["verdict"].startswith("not comparable")  # contact switching
    # the phase never reaches -180°: an infinite gain margin, "inf" by ppp_pin.jsonable's rule
    # (the copy analysis.py had wrote null, as for a missing number)
    assert data["force_loop_margin"]["gain_margin"] == "inf"
    assert main(["analyze", "no_such_experiment"]) == 2
    assert "valid names" in capsys.readouterr().err
    assert main(["analyze", "joint_pd_gravity", "--set", "Kp=abc"]) == 2
    assert "Kp" in capsys.readouterr().err
    assert set(analysis.analysable()) == set(experiments.names())


def test_readme_analysis_snippet_runs():
    import re
    import subprocess
    import sys
    from pathlib import Path

    text = (Path(__file__).resolve().parent.parent / "README.md").read_text()
    section = text.split("## Closed-loop analysis", 1)[1]
    block = re.findall(r"```python\n(.*?)```", section, flags=re.S)[0]
    done = subprocess.run([sys.executable, "-c", block], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip().splitlines()[-1] == "agrees"


def test_module_docstring_example():
    import doctest

    assert doctest.testmod(analysis).failed == 0
