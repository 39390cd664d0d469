"""A run is called diverged exactly on evidence, and `settled` is honest (ppp_pin.envelope):
energy made out of nothing, a sampled loop unstable at its dt while the stops hold it; a
velocity limit is informational. References: the analysis, closed forms for the PPP."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pinocchio as pin
import pytest

from ppp_pin import envelope, experiments, load_robot
from ppp_pin.cli import main
from ppp_pin.errors import SimulationError


@pytest.fixture(scope="module")
def ppp():
    return load_robot()


def test_the_two_reported_divergences_exit_1_naming_the_evidence(tmp_path, capsys):
    out = str(tmp_path)
    stiff = ["--set", "Kp=1e9", "--set", "Kd=0", "--set", "torque_limit=1e12"]
    assert main(["run", "joint_pd_gravity", "--out", out, *stiff]) == 1
    err = capsys.readouterr().err
    assert "diverged" in err and "dt = 0.001 s" in err and "spectral radius" in err
    assert "'d1'" in err and "end stops" in err
    assert main(["run", "compliance_contact", "--out", out, "--set", "stiffness=1e9"]) == 1
    err = capsys.readouterr().err
    assert "diverged at t = " in err and "energy" in err and "smaller dt" in err
    assert "Traceback" not in err
    assert list(tmp_path.iterdir()) == []  # no result of a diverged run


@pytest.mark.parametrize("dt", ["0.1", "0.5"])
def test_a_sampled_loop_unstable_at_its_dt_held_by_the_stops_is_a_divergence(
    tmp_path, capsys, dt
):
    # The PPP's joint PD is unstable when sampled at dt = 0.1 s or 0.5 s (ρ(Φ) 4.65, 68: the
    # report's gains, max stable dt 0.045 s); the end stops keep the state bounded, so only
    # the analysis is evidence. Under "record" the same run runs away.
    args = ["run", "joint_pd_gravity", "--out", str(tmp_path), "--set", f"dt={dt}",
            "--set", "torque_limit=1e9"]
    assert main(args) == 1
    err = capsys.readouterr().err
    assert "diverged" in err and "spectral radius" in err and "max stable dt 0.04" in err
    assert main([*args, "--set", "joint_limits=record"]) == 1
    assert "diverged" in capsys.readouterr().err
    assert list(tmp_path.iterdir()) == []


def _card(tmp_path, source, velocity):
    """The built-in card ``source`` with every joint's velocity limit replaced (None: removed,
    the card's default)."""
    from ppp_pin.robot import data_dir

    lines = (data_dir() / source).read_text().splitlines()
    kept = [line for line in lines if not line.startswith("velocity")]
    if velocity is not None:
        kept = [
            f"{line}\nvelocity = {velocity}" if line.startswith("effort") else line
            for line in kept
        ]
    path = tmp_path / f"v{velocity}_{source}"
    path.write_text("\n".join(kept) + "\n")
    return path


@pytest.mark.parametrize("velocity", [0.0, None])
def test_chattering_between_the_stops_without_velocity_limits_is_a_divergence(
    tmp_path, capsys, velocity
):
    # A card whose joints have velocity 0 or none: Kd = 1e7 makes the sampled loop unstable
    # (Kd dt / m ≫ 2) and the joints jump between their stops with 1e8 N; no velocity bound
    # is needed to call it diverged.
    card = _card(tmp_path, "ppp.toml", velocity)
    args = ["run", "joint_pd_gravity", "--robot", str(card), "--out", str(tmp_path / "out"),
            "--set", "Kd=1e7", "--set", "torque_limit=1e12"]
    assert main(args) == 1
    err = capsys.readouterr().err
    assert "diverged" in err and "spectral radius" in err and "arrivals at the stops" in err
    assert not (tmp_path / "out").exists() or list((tmp_path / "out").iterdir()) == []


def _student_joint(name, a, d):
    """A card joint: revolute about a vertical axis, an aluminium box link of length a."""
    link = (f'{{ shape = "box", size = [{a}, 0.03, 0.03], center = [{-a / 2}, 0.0, 0.0], '
            f'density = 2700.0 }}')
    fields = {"name": f'"{name}"', "type": '"revolute"', "theta": 0.0, "alpha": 0.0, "a": a,
              "d": d, "limits": [-3.0, 3.0], "effort": 50.0, "link": link}
    return "[[joints]]\n" + "".join(f"{key} = {value}\n" for key, value in fields.items())


STUDENT_RR = ('name = "rr"\ngravity = [0.0, 0.0, -9.81]\n' + _student_joint("q1", 0.3, 0.1)
              + _student_joint("q2", 0.25, 0.0))


def test_a_stable_pd_faster_than_the_informational_velocity_limit_succeeds(tmp_path, capsys):
    # A student's RR card without velocity (default 1 rad/s): PD Kp 50, Kd 5 to a set point
    # 1.9 rad away. Its sampled loop is stable (the analysis: ρ < 1) and the elbow moves at
    # over 10 rad/s; the velocity limit is informational, so the run is a result.
    card = tmp_path / "rr.toml"
    card.write_text(STUDENT_RR)
    sets = ["--set", "Kp=50", "--set", "Kd=5", "--set", "q_d=[2.5,2.5]"]
    assert main(["run", "joint_pd_gravity", "--robot", str(card), "--out", str(tmp_path),
                 "--no-plot", *sets]) == 0
    assert "diverged" not in capsys.readouterr().err
    with np.load(tmp_path / "joint_pd_gravity.npz") as arrays:
        assert np.abs(arrays["dq"]).max() > 10.0  # beyond 10 × the card's default limit
        np.testing.assert_allclose(arrays["q"][-1], [2.5, 2.5], atol=1e-6)


@pytest.fixture(scope="module")
def short():
    return experiments.run("joint_pd_gravity", duration=0.05).sim


def test_energy_made_out_of_nothing_is_a_divergence_under_every_policy(ppp, short):
    # 100 m/s on d3 at t = 0.03 s: kinetic energy ½ m v² of thousands of J, where the start
    # (at rest), gravity and the ±50 N actuators over millimetres supplied a few J at most.
    envelope.check(ppp, short)
    for policy in ("stop", "record", "error"):
        settings = dataclasses.replace(short.settings, joint_limits=policy)
        dq = short.dq.copy()
        dq[30, 2] = 100.0
        with pytest.raises(SimulationError, match=r"diverged at t = 0\.0300 s: kinetic"):
            envelope.check(ppp, dataclasses.replace(short, dq=dq, settings=settings))


def test_a_penetration_the_energy_cannot_pay_for_is_a_divergence(ppp):
    # In contact at rest: ½ K d² of the spring at a depth d that 10 × every joule the run was
    # given (its start, gravity, the actuators' positive work: summed here from its arrays)
    # cannot pay for.
    sim = experiments.run("compliance_contact", duration=0.05).sim
    env = sim.environment
    normal = np.asarray(env.normal) / np.linalg.norm(env.normal)
    work = np.sum(np.maximum(np.einsum("ij,ij->i", sim.tau[:-1], np.diff(sim.q, axis=0)), 0))
    masses = [inertia.mass for inertia in list(ppp.model.inertias)[1:]]
    released = 9.81 * sum(masses) * 0.5  # more than falling the whole range
    start = 0.5 * env.stiffness * max(0.0, (sim.x[0] - env.rest_position) @ normal) ** 2
    available = start + released + work
    deep = math.sqrt(2.0 * 10.0 * available / env.stiffness) * 1.5
    x = sim.x.copy()
    x[20] = np.asarray(env.rest_position) + deep * normal
    with pytest.raises(SimulationError, match=r"t = 0\.0200 s: kinetic and contact energy"):
        envelope.check(ppp, dataclasses.replace(sim, x=x))


def test_the_sampled_loop_verdict_needs_both_instability_and_chatter(short, ppp):
    q = short.q.copy()
    q[10:20, 0] = ppp.q_upper[0]  # one arrival at d1's upper stop
    unsaturated = dataclasses.replace(short, tau_command=np.zeros_like(short.tau_command))
    once = dataclasses.replace(unsaturated, q=q)
    envelope.check_sampled_loop(ppp, once, 1.5, 0.01)  # unstable, but no chatter
    q[25:30, 0] = ppp.q_lower[0]  # and a second, at its lower stop
    twice = dataclasses.replace(unsaturated, q=q)
    envelope.check_sampled_loop(ppp, twice, 0.99, 0.01)  # chatter, but a stable loop
    envelope.check_sampled_loop(ppp, twice, None, None)  # not analysed: no evidence
    with pytest.raises(SimulationError, match=r"'d1' 2 times"):
        envelope.check_sampled_loop(ppp, twice, 1.5, 0.01)
    record = dataclasses.replace(twice, settings=dataclasses.replace(
        short.settings, joint_limits="record"))
    envelope.check_sampled_loop(ppp, record, 1.5, 0.01)  # no stops: a runaway shows itself
    command = twice.tau_command.copy()
    command[5, 1] = 2.0 * twice.torque_limit[1]  # one saturated sample elsewhere: no excuse
    with pytest.raises(SimulationError, match=r"'d1' 2 times"):
        envelope.check_sampled_loop(ppp, dataclasses.replace(twice, tau_command=command), 1.5, 0.01)
    command[9, 0] = 2.0 * twice.torque_limit[0]  # the step into the first arrival saturated
    with pytest.raises(SimulationError, match=r"'d1' 2 times"):
        envelope.check_sampled_loop(ppp, dataclasses.replace(twice, tau_command=command), 1.5, 0.01)
    command[24, 0] = -2.0 * twice.torque_limit[0]  # and into the second: a saturated cycle
    saturated = dataclasses.replace(twice, tau_command=command)
    envelope.check_sampled_loop(ppp, saturated, 1.5, 0.01)  # the actuators bound it


@pytest.mark.parametrize(
    "sets", [["dt=0.1", "torque_limit=100"], ["dt=0.5"]], ids=["dt0.1-100N", "dt0.5-50N"]
)
def test_an_unstable_sampled_loop_partly_saturated_is_still_a_divergence(tmp_path, capsys, sets):
    # ρ(Φ) 4.65 and 68 (max stable dt 0.045 s) and the joints arrive at their stops from
    # steps whose command was within the limit: the unstable linear loop, not the actuators'
    # bound, drove them (the PPP's d3 bounces every step; at 0.5 s every joint goes stop to
    # stop). Saturation on some samples excuses none of it.
    args = ["run", "joint_pd_gravity", "--out", str(tmp_path), "--no-plot"]
    assert main([*args, *[item for key in sets for item in ("--set", key)]]) == 1
    err = capsys.readouterr().err
    assert "diverged" in err and "spectral radius" in err and "arrivals at the stops" in err


@pytest.mark.parametrize(
    "sets",
    [["Kd=1e7", "torque_limit=1e12"], ["dt=0.1", "torque_limit=1e9"]],
    ids=["Kd1e7", "dt0.1"],
)
def test_an_rk4_run_the_stops_hold_on_an_unstable_sampled_loop_is_a_divergence(
    tmp_path, capsys, sets
):
    # Under RK4 too the law's τ is held over the step: Kd = 1e7 N s/m at 1 ms (Kd dt / m in
    # the thousands) and the report's gains at dt = 0.1 s (beyond RK4's 0.05 s) make the
    # sampled loop unstable, and the joints jump between their stops every step. The
    # evidence is RK4's own discrete map (analysis.rk4_discrete_map), not Euler's.
    args = ["run", "joint_pd_gravity", "--out", str(tmp_path), "--no-plot",
            "--set", "integrator=rk4", *[item for key in sets for item in ("--set", key)]]
    assert main(args) == 1
    err = capsys.readouterr().err
    assert "diverged" in err and "spectral radius" in err and "arrivals at the stops" in err
    assert list(tmp_path.iterdir()) == []


def test_energy_before_the_stops_enters_the_ledger(ppp, short):
    # A row whose step reached 1e6 J before the stops took it, on a step whose held torque
    # (±50 N over millimetres) did joules of work: energy out of nothing. The same state
    # with the kinetic energy that work pays for is no evidence.
    q_before = short.q[12].copy()
    q_before[2] += 1e-3  # 1 mm further along d3 than the row, before the stop put it back
    along = float(short.tau[11] @ (q_before - short.q[11]))
    envelope.check(ppp, short, {12: (0.5 * max(along, 0.0), q_before)})
    with pytest.raises(SimulationError, match=r"diverged at t = 0\.0120 s: kinetic"):
        envelope.check(ppp, short, {12: (1e6, q_before)})


def test_the_energy_ledger_sees_every_row(ppp):
    # A spike on a row the former 256-row screen skipped (rows linspace(0, N-1, 256)).
    sim = experiments.run("joint_pd_gravity", duration=2.0).sim
    screened = set(np.linspace(0, len(sim.t) - 1, 256).astype(int).tolist())
    row = next(r for r in range(1000, len(sim.t)) if r not in screened)
    envelope.check(ppp, sim)
    dq = sim.dq.copy()
    dq[row, 2] = 100.0
    with pytest.raises(SimulationError, match=rf"diverged at t = {sim.t[row]:.4f} s: kinetic"):
        envelope.check(ppp, dataclasses.replace(sim, dq=dq))


def test_a_robot_with_a_continuous_joint_has_its_energy_checked(tmp_path):
    # link1dof with its joint continuous (nq = 2, nv = 1): the ledger's work is
    # τ pin.difference(q_j, q_{j+1}); a swing under a 0.5 N m torque passes, a spike of
    # 100 rad/s (½ I ω², thousands of times the joules available) is a divergence.
    from ppp_pin.robot import urdf_path
    from ppp_pin.sim import simulate

    path = tmp_path / "continuous.urdf"
    path.write_text(urdf_path("link1dof").read_text().replace(
        'type="revolute"', 'type="continuous"', 1))
    robot = load_robot(path)
    assert (robot.nq, robot.nv) == (2, 1)
    sim = simulate(robot, lambda t, q, dq, h: np.array([0.5]), np.array([0.0]), duration=0.5)
    held, available = envelope.energy_ledger(robot, sim)
    step = np.arctan2(sim.q[1:, 1], sim.q[1:, 0]) - np.arctan2(sim.q[:-1, 1], sim.q[:-1, 0])
    work = np.concatenate(([0.0], np.cumsum(np.maximum(0.5 * step, 0.0))))
    potential = [pin.computePotentialEnergy(robot.model, robot.data, q) for q in sim.q]
    released = potential[0] - np.minimum.accumulate(potential)
    np.testing.assert_allclose(available, held[0] + released + work, rtol=1e-12, atol=1e-15)
    dq = sim.dq.copy()
    dq[200, 0] = 100.0
    with pytest.raises(SimulationError, match=r"diverged at t = 0\.2000 s: kinetic"):
        envelope.check(robot, dataclasses.replace(sim, dq=dq))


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
