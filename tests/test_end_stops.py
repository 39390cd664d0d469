"""End stops as unilateral constraints (ppp_pin.sim, joint_limits="stop") on coupled robots:
a torque held at a stop moves no other joint, an arrival keeps the other joints' generalized
momentum and never adds energy, a pull releases the joint; the PPP (diagonal B) keeps the old
rule; MuJoCo's joint limits agree where the two models do."""

from __future__ import annotations

import numpy as np
import pytest

from ppp_pin import dynamics, experiments
from ppp_pin.robots import resolve_robot
from ppp_pin.sim import simulate

COUPLED = ("rrp", "rpr", "ur5")
INTEGRATORS = ("euler", "rk4")


@pytest.fixture(scope="module", params=COUPLED)
def robot(request):
    return resolve_robot(request.param)


def _inside(robot, fraction=0.3):
    """A configuration inside the joint box (a fraction of the way from the lower limits)."""
    return robot.q_lower + fraction * (robot.q_upper - robot.q_lower)


def _gravity_compensation(robot):
    return lambda t, q, dq, h_e: dynamics.gravity(robot, q)


@pytest.mark.parametrize("integrator", INTEGRATORS)
def test_torque_held_at_stops_moves_no_other_joint(robot, integrator):
    # Joint 0 on its upper stop, joint 1 on its lower one, each pushed into it by 0.3 N m (or
    # N) beyond gravity's compensation: B q̈ + n = τ + Eᵀ S μ with q̇ = 0 gives q̈ = 0 and the
    # reactions μ = 0.3 pushing back, on those two joints only, whatever B couples.
    q0 = _inside(robot)
    q0[0], q0[1] = robot.q_upper[0], robot.q_lower[1]
    push = np.zeros(robot.nv)
    push[0], push[1] = 0.3, -0.3

    def law(t, q, dq, h_e):
        return dynamics.gravity(robot, q) + push

    sim = simulate(robot, law, q0, duration=0.3, dt=1e-3, integrator=integrator)
    np.testing.assert_allclose(sim.q, np.tile(q0, (len(sim.t), 1)), rtol=0, atol=1e-12)
    np.testing.assert_allclose(sim.dq, 0.0, atol=1e-12)
    np.testing.assert_allclose(sim.stop_reaction[:-1], np.tile(-push, (len(sim.t) - 1, 1)),
                               atol=1e-9)
    assert sim.limit_events == ()  # held on the limit, never beyond it


@pytest.mark.parametrize("integrator", INTEGRATORS)
def test_torque_pulling_away_releases_the_joint(robot, integrator):
    # On its upper stop with a torque pulling it down: no reaction, the free motion
    # q̈ = B⁻¹(τ − n) from rest (n = g, compensated): q̈(0) = −0.3 B⁻¹ e_0.
    q0 = _inside(robot)
    q0[0] = robot.q_upper[0]
    pull = -0.3 * np.eye(robot.nv)[0]

    def law(t, q, dq, h_e):
        return dynamics.gravity(robot, q) + pull

    dt = 1e-4
    sim = simulate(robot, law, q0, duration=0.05, dt=dt, integrator=integrator)
    assert not np.any(sim.stop_reaction)
    expected = np.linalg.solve(dynamics.mass_matrix(robot, q0), pull)
    scale = np.abs(expected).max()  # one step: q̈(0) to O(dt)
    np.testing.assert_allclose(sim.dq[1] / dt, expected, rtol=1e-3, atol=1e-4 * scale)
    assert sim.q[-1, 0] < robot.q_upper[0]


def test_stops_solve_the_complementarity_problem_exactly(robot):
    # Joints 0 and 1 both on their upper stops; the net torque f = τ − n presses joint 0 in
    # and pulls joint 1 out, and B's coupling decides. The closed form of each active set:
    # {0}: μ0 = −(B⁻¹f)_0 / (B⁻¹)_00, q̈ = B⁻¹(f + e_0 (−μ0)). Whichever of {}, {0}, {1},
    # {0, 1} satisfies μ ≥ 0 and the stops' rates ≤ 0 (no joint moves into its stop) is the
    # motion: here written out case by case, then compared with the first step.
    q0 = _inside(robot, 0.5)
    q0[0], q0[1] = robot.q_upper[0], robot.q_upper[1]
    B = dynamics.mass_matrix(robot, q0)
    W = np.linalg.inv(B)
    f = np.zeros(robot.nv)
    f[0], f[1] = 1.0, -0.02
    candidates = {
        (): W @ f,
        (0,): W @ (f - np.eye(robot.nv)[0] * (W @ f)[0] / W[0, 0]),
        (1,): W @ (f - np.eye(robot.nv)[1] * (W @ f)[1] / W[1, 1]),
        (0, 1): np.zeros(robot.nv),
    }
    valid = []
    for active, ddq in candidates.items():
        force = B @ ddq - f  # the stops' torque, −μ on upper stops
        pushes_away = all(force[j] <= 1e-12 for j in active)
        holds = all(ddq[j] <= 1e-12 for j in (0, 1) if j not in active)
        only_stops = np.allclose(np.delete(force, list(active)), 0.0, atol=1e-12)
        if pushes_away and holds and only_stops:
            valid.append((active, ddq))
    assert len(valid) == 1
    _, expected = valid[0]

    def law(t, q, dq, h_e):
        return dynamics.gravity(robot, q) + f

    dt = 1e-5
    sim = simulate(robot, law, q0, duration=10 * dt, dt=dt)
    np.testing.assert_allclose(sim.dq[1] / dt, expected, rtol=1e-6, atol=1e-9)


def _coupled_joint(robot, q):
    """The joint most coupled to another by B(q): max_k≠j |B_jk| / sqrt(B_jj B_kk)."""
    B = dynamics.mass_matrix(robot, q)
    scale = np.sqrt(np.outer(np.diag(B), np.diag(B)))
    coupling = np.abs(B) / scale - np.eye(robot.nv)
    return int(np.argmax(coupling.max(axis=1)))


def _thrown(robot, j=None):
    """(q0, q̇0, j): joint j (default: the most coupled) thrown at 2 rad/s (or m/s) towards
    its upper stop from 0.05 below it, the others at rest 0.3 of their ranges up."""
    q0 = _inside(robot, 0.3)
    j = _coupled_joint(robot, q0) if j is None else j
    q0[j] = robot.q_upper[j] - 0.05
    dq0 = np.zeros(robot.nv)
    dq0[j] = 2.0
    return q0, dq0, j


def _throw(robot, integrator, dt=1e-4, duration=0.1):
    """:func:`_thrown` under gravity compensation: free motion B q̈ + C q̇ + F_v q̇ = 0 until
    the arrival."""
    q0, dq0, j = _thrown(robot)
    law = _gravity_compensation(robot)
    return simulate(robot, law, q0, dq0, duration=duration, dt=dt, integrator=integrator), j


@pytest.mark.parametrize("integrator", INTEGRATORS)
def test_arrival_keeps_other_joints_momentum(robot, integrator):
    # The impulse acts on joint 0 alone: Δ(B q̇) = e_0 P, so (B q̇)_j of every other joint is
    # continuous across the arrival (it changes only as smoothly as between other steps), and
    # joint 0 stops: q̇_0⁺ = 0. (The old rule, q̇_0 := 0 alone, changed (B q̇)_j by
    # B_j0 q̇_0 ~ O(1), e.g. flipping the sign of (B q̇)_2 on the RRP.)
    sim, j = _throw(robot, integrator)
    others = np.arange(robot.nv) != j
    rows = np.flatnonzero(np.abs(sim.stop_reaction[:, j]) > 0)
    assert rows.size, "the joint never reached its stop"
    k = int(rows[0])  # step k arrives: row k + 1 is on the stop
    assert sim.q[k + 1, j] == robot.q_upper[j] and sim.dq[k + 1, j] == 0.0
    momentum = np.array([dynamics.mass_matrix(robot, q) @ v for q, v in zip(sim.q, sim.dq)])
    before = np.abs(momentum[k, others])
    assert before.max() > 1e-3  # the coupling is there: (B q̇)_j ≠ 0 for another joint
    jump = np.abs(momentum[k + 1, others] - momentum[k, others])
    smooth = np.abs(np.diff(momentum[k - 5 : k + 1, others], axis=0)).max(axis=0)
    # to O(dt): the arrival's position (|q − q_lim| ≤ q̇ dt = 2e-4) moves B(q) by that much
    assert np.all(jump <= 3.0 * smooth + 1e-3 * before.max()), (jump, smooth)
    # and the kinetic energy lost is the impulse's, ½ q̇_j² / (B⁻¹)_jj at the arrival
    energy = [
        dynamics.kinetic_energy(robot, q, v) for q, v in zip(sim.q[k : k + 2], sim.dq[k : k + 2])
    ]
    W = np.linalg.inv(dynamics.mass_matrix(robot, sim.q[k]))
    loss = 0.5 * sim.dq[k, j] ** 2 / W[j, j]
    np.testing.assert_allclose(energy[0] - energy[1], loss, rtol=0.05)


@pytest.mark.parametrize("integrator", INTEGRATORS)
def test_energy_never_grows_at_the_stops(robot, integrator):
    # Every joint thrown towards a stop (alternating sides, 0.2 of its range away, at one
    # range per second up to 3), gravity compensated: free motion with joint damping between
    # arrivals, inelastic impulses and held joints at the stops. The kinetic energy T may
    # only fall (to the integrator's error over a step: 1e-6 of T for RK4, 1e-5 for Euler at
    # the UR5's 3 rad/s), and at each arrival it falls.
    up = np.arange(robot.nv) % 2 == 0
    span = robot.q_upper - robot.q_lower
    q0 = robot.q_lower + np.where(up, 0.8, 0.2) * span
    dq0 = np.where(up, 1.0, -1.0) * np.minimum(span, 3.0)
    law = _gravity_compensation(robot)
    sim = simulate(robot, law, q0, dq0, duration=1.5, dt=2e-4, integrator=integrator)
    assert len(sim.limit_events) >= 2  # several arrivals
    energy = np.array([dynamics.kinetic_energy(robot, q, v) for q, v in zip(sim.q, sim.dq)])
    change = np.diff(energy)
    assert change.max() <= (1e-6 if integrator == "rk4" else 1e-5) * energy[0]
    for event in sim.limit_events:  # each joint's first arrival: step k ends beyond the stop
        k = round(event.first_time / sim.settings.dt) - 1
        assert change[k] < 0.0, event
    assert energy[-1] < 0.9 * energy[0]


def test_diagonal_B_keeps_the_old_rule():
    # The PPP's B is diagonal: a joint held at its stop leaves the others exactly as without
    # the stop ("record"), and is put on its limit with its velocity zeroed.
    ppp = resolve_robot("ppp")
    tau = np.array([30.0, 47.8728 + 2.0, -3.0])  # d1 pushed up, d2, d3 moving freely

    def law(t, q, dq, h_e):
        return tau

    stop = simulate(ppp, law, np.zeros(3), duration=0.5, joint_limits="stop")
    free = simulate(ppp, law, np.zeros(3), duration=0.5, joint_limits="record")
    reached = stop.q[:, 0] == ppp.q_upper[0]
    assert reached.any() and np.all(stop.dq[reached, 0] == 0.0)
    np.testing.assert_allclose(stop.q[:, 1:], free.q[:, 1:], rtol=0, atol=1e-12)
    held = np.flatnonzero(reached)[1:-1]  # after the arrival: the held reaction −(τ_1 − g_1)
    np.testing.assert_allclose(stop.stop_reaction[held, 0], -tau[0], rtol=1e-12)


# --- MuJoCo ------------------------------------------------------------------------------------


def _mujoco_model(robot, timestep):
    mujoco = pytest.importorskip("mujoco", reason="MuJoCo not installed (pip install mujoco)")
    model = mujoco.MjModel.from_xml_path(str(robot.urdf))
    model.opt.timestep = timestep
    model.opt.integrator = mujoco.mjtIntegrator.mjINT_RK4
    model.jnt_solref[:] = [20 * timestep, 1.0]  # stiff, critically damped limits
    return mujoco, model


def test_arrival_agrees_with_mujoco():
    # MuJoCo's limit is a stiff, critically damped soft constraint: its arrival lasts a few ms,
    # then the joint rests on the stop and the others move on with the momentum the impulse
    # left them; ppp-pin's inelastic impulse is that limit. Gravity off in MuJoCo, compensated
    # in ppp-pin: the same free dynamics (the same URDF: B and the damping agree). The RRP's
    # shoulder, thrown at its stop, stays there while the elbow swings on (where the two
    # models agree; a joint that the others' motion pulls off its stop again leaves a soft
    # stop at another instant than a rigid one).
    robot = resolve_robot("rrp")
    dt, steps = 1e-4, 3000
    mujoco, model = _mujoco_model(robot, dt)
    model.opt.gravity[:] = 0.0
    data = mujoco.MjData(model)
    q0, dq0, j = np.array([2.55, 0.3, 0.25]), np.array([2.0, 0.0, 0.0]), 0
    data.qpos[:], data.qvel[:] = q0, dq0
    velocities = [data.qvel.copy()]
    positions = [data.qpos.copy()]
    for _ in range(steps):
        mujoco.mj_step(model, data)
        velocities.append(data.qvel.copy())
        positions.append(data.qpos.copy())
    law = _gravity_compensation(robot)
    sim = simulate(robot, law, q0, dq0, duration=steps * dt, dt=dt, integrator="rk4")
    assert np.any(sim.stop_reaction[:, j])
    after = slice(2000, steps + 1)  # 0.2-0.3 s, 0.17 s after the arrival
    moving = np.abs(sim.dq[after][:, np.arange(robot.nv) != j]).max()
    assert moving > 0.1  # the other joints move on: B couples them (the old rule: 0.02 rad/s)
    np.testing.assert_allclose(np.array(velocities)[after], sim.dq[after], atol=1e-2)
    np.testing.assert_allclose(np.array(positions)[after], sim.q[after], atol=2e-3)


def test_held_reaction_agrees_with_mujoco():
    # The RRP's shoulder pushed (0.5 N m) onto its upper stop, the quill resting on its lower
    # stop under gravity: MuJoCo's constraint force settles at the reactions ppp-pin holds.
    robot = resolve_robot("rrp")
    dt = 1e-4
    mujoco, model = _mujoco_model(robot, dt)
    data = mujoco.MjData(model)
    q0 = np.array([robot.q_upper[0], 0.4, robot.q_upper[2]])
    push = np.array([0.5, 0.0, 0.0])
    data.qpos[:] = q0
    for _ in range(3000):
        mujoco.mj_forward(model, data)
        data.qfrc_applied[:] = push
        mujoco.mj_step(model, data)
    sim = simulate(robot, lambda t, q, dq, h_e: push, q0, duration=0.3, dt=dt)
    np.testing.assert_allclose(sim.stop_reaction[-2], data.qfrc_constraint, atol=2e-3)
    np.testing.assert_allclose(sim.q[-1], data.qpos, atol=2e-3)


def test_the_reaction_is_saved_and_drawn_where_a_stop_acted(tmp_path):
    # The RRP's joint PD driven to a set point on q1's upper stop from 0.3 rad below it: q1
    # arrives at the stop (the impulse) and rests there; the reaction is in the npz and in the
    # scope's τ1 panel, on joint 1 only.
    from ppp_pin.plotting import scope

    rrp = resolve_robot("rrp")
    middle = _inside(rrp, 0.5).tolist()
    q_d = [float(rrp.q_upper[0]), *middle[1:]]
    result = experiments.run("joint_pd_gravity", robot="rrp", q_d=q_d,
                             q_start=[2.3, *middle[1:]], duration=1.0)
    reaction = result.sim.stop_reaction
    assert np.any(reaction[:, 0]) and not np.any(reaction[:, 1:])
    assert "stop_reaction" in result.npz_arrays()
    figure = scope(result)
    labels = [line.get_label() for axis in figure.axes for line in axis.get_lines()]
    assert "end stop's reaction on joint 1" in labels
    assert "end stop's reaction on joint 2" not in labels
    free = experiments.run("joint_pd_gravity", robot="rrp", duration=0.1)
    assert "stop_reaction" not in free.npz_arrays()  # no stop reached: not written
