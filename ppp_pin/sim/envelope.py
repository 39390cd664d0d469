"""The physical envelope of a run: a state outside it is a divergence, never a result.

A run is called diverged exactly when there is evidence of it, under every joint-limit
policy and whether or not the robot has velocity limits:

- a **non-finite or runaway state** (|q̇| > 1e6), found by :func:`ppp_pin.sim.simulate` as
  the run goes;
- **energy beyond what the start, gravity, the actuators and the environment can supply**
  (:func:`check`, on every :class:`~ppp_pin.sim.SimulationResult` before it is returned). At
  row k the kinetic energy of the links and the energy held by the contact spring,

  .. math:: E_k = T_k + \\tfrac12 K \\max(0, n^T (x_k - x_r))^2,

  can at most be what was there at the start plus the potential energy gravity has released
  plus the positive work of the applied (held) torques,

  .. math:: A_k = E_0 + \\big(U_0 - \\min_{j \\le k} U_j\\big)
            + \\sum_{j < k} \\max\\big(0, \\tau_j^T (q_{j+1} \\ominus q_j)\\big)

  (q_{j+1} ⊖ q_j = ``pin.difference``, q_{j+1} − q_j on a vector-space q; damping,
  friction and the end stops only take energy away), at every row. Where the end stops
  acted, the state the step reached before them (T⁻_k at q⁻_k) is weighed the same way,
  against the work of the held torque along that step (:func:`energy_ledger`): energy an
  unstable integration made, under any integrator, that a stop then dissipated. A run with
  E_k > ``ENERGY_FACTOR`` A_k + 1e-9 J (10×: an integration error of a stable run, even of
  semi-implicit Euler near its step limit, stays well below) made energy out of nothing:
  an unstable integration (e.g. a contact too stiff for the step), which an end stop or a
  contact could otherwise hide;
- a **sampled loop the analysis finds unstable at this dt** (ρ(Φ(dt)) > 1,
  :mod:`ppp_pin.analysis`) while the run chatters between its end stops, not every arrival
  driven by a saturated torque (:func:`check_sampled_loop`, called by
  :func:`ppp_pin.experiments.run`): the actuators really supply that energy, and under
  ``joint_limits="stop"`` the stops keep the state bounded, so the run would look like a
  result. A run each of whose arrivals at the stops came from a step that saturated that
  joint is bounded by its actuators: its chatter is a limit cycle of the saturated loop (a
  result, with the saturation in its notes), not a divergence.

A joint's **velocity limit** (the URDF's ``velocity``, a card's ``velocity``) is
**informational**: it is written into the URDF and reported, never enforced, and a run that
exceeds it is not a failure (an order of magnitude beyond it is still a motion the
actuators can produce, e.g. a stiff PD on a light joint).

:func:`settled` says whether a run ended at rest (its metrics carry it as ``settled``).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np
import pinocchio as pin

from ppp_pin import settling
from ppp_pin.errors import SimulationError
from ppp_pin.sim.stops import LIMIT_TOLERANCE

__all__ = [
    "ENERGY_FACTOR",
    "arrivals",
    "check",
    "check_sampled_loop",
    "energy_ledger",
    "settled",
]

ENERGY_FACTOR = 10.0
ENERGY_FLOOR = 1e-9  # [J]: below it, energies are rounding residues


def energy_ledger(
    robot: Any, result: Any, before_stops: Mapping[int, tuple[float, Any]] | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """The energy balance of the module docstring at every row of ``result``:
    (E_k [J], A_k [J]), each (N,).

    ``before_stops`` maps a row k to (T⁻_k [J], q⁻_k): the kinetic energy and position of
    the state its step reached before the end stops acted on it (their projection and an
    arrival's impulse, :func:`ppp_pin.sim.simulate`). There the ledger also weighs that
    state, E⁻_k = T⁻_k + the row's spring energy, against what could have brought it there,
    A⁻_k (the work of the held τ_{k−1} along the step to q⁻_k, the potential released down
    to U(q⁻_k)), and the row's pair (E_k, A_k) is the one of the two with the larger E/A: so
    energy an unstable integration made and a stop then dissipated counts as evidence,
    whatever the integrator. The actuators' work uses the displacement
    between consecutive rows,
    ``pin.difference(q_j, q_{j+1})`` (nv values; q_{j+1} − q_j when nq = nv, also on a model
    whose q is not a vector space, e.g. a continuous joint); the potential energy released
    is the running minimum.
    """
    model, data = robot.model, robot.data
    q, dq = result.q, result.dq
    count = len(result.t)
    kinetic = np.array([pin.computeKineticEnergy(model, data, q[r], dq[r]) for r in range(count)])
    potential = np.array([pin.computePotentialEnergy(model, data, q[r]) for r in range(count)])
    spring = np.zeros(count)
    environment = result.environment
    if environment is not None:
        normal = np.asarray(environment.normal, dtype=float)
        normal = normal / np.linalg.norm(normal)
        depth = (result.x - np.asarray(environment.rest_position, dtype=float)) @ normal
        spring = 0.5 * float(environment.stiffness) * np.maximum(depth, 0.0) ** 2
    if q.shape[1] == dq.shape[1]:
        step = np.diff(q, axis=0)
    else:
        step = np.array([pin.difference(model, q[r], q[r + 1]) for r in range(count - 1)])
    power = np.einsum("ij,ij->i", result.tau[:-1], step.reshape(count - 1, dq.shape[1]))
    work = np.concatenate(([0.0], np.cumsum(np.maximum(power, 0.0))))
    held = kinetic + spring
    lowest = np.minimum.accumulate(potential)
    available = held[0] + potential[0] - lowest + work
    for row, (energy, q_before) in (before_stops or {}).items():
        if row == 0:
            continue  # a start on a stop: no step brought it there
        along = float(result.tau[row - 1] @ pin.difference(model, q[row - 1], q_before))
        lowest_before = min(lowest[row - 1], pin.computePotentialEnergy(model, data, q_before))
        supplied = held[0] + potential[0] - lowest_before + work[row - 1] + max(0.0, along)
        made = energy + spring[row]
        if made * available[row] > held[row] * supplied:  # E⁻/A⁻ > E/A
            held[row], available[row] = made, supplied
    return held, available


def _check_energy(
    robot: Any, result: Any, before_stops: Mapping[int, tuple[float, Any]] | None
) -> None:
    held, available = energy_ledger(robot, result, before_stops)
    beyond = held > ENERGY_FACTOR * available + ENERGY_FLOOR
    if not beyond.any():
        return
    row = int(np.argmax(beyond))
    raise SimulationError(
        f"simulation diverged at t = {float(result.t[row]):.4f} s: kinetic and contact energy "
        f"{held[row]:.6g} J, more than {ENERGY_FACTOR:g} × the {available[row]:.6g} J the "
        f"start, gravity and the actuators' work could supply (q = {result.q[row].tolist()}, "
        f"dq = {result.dq[row].tolist()}; step dt = {result.settings.dt} s, integrator "
        f"{result.settings.integrator!r}: an unstable integration, try a smaller dt)"
    )


def arrivals(robot: Any, result: Any) -> dict[str, int]:
    """How many times each joint arrived at one of its end stops (``joint_limits="stop"``:
    a row on a limit, within the simulator's 1e-9, after a row off that limit, e.g. on the
    other one), by joint name (joints that never did left out)."""
    counts = _arrival_rows(robot, result).sum(axis=0)
    names = tuple(result.joint_names) or tuple(robot.joint_names)
    return {name: int(n) for name, n in zip(names, counts) if n}


def _arrival_rows(robot: Any, result: Any) -> np.ndarray:
    """(N, nv) booleans: row k is an arrival of joint i at one of its stops (:func:`arrivals`);
    all False on a model whose q is not a vector space (no per-joint stops)."""
    q = np.asarray(result.q)
    rows = np.zeros((len(q), robot.nv), dtype=bool)
    if q.shape[1] != robot.nv:
        return rows
    for on in (q <= robot.q_lower + LIMIT_TOLERANCE, q >= robot.q_upper - LIMIT_TOLERANCE):
        rows[1:] |= on[1:] & ~on[:-1]
    return rows


def check_sampled_loop(
    robot: Any, result: Any, spectral_radius: float | None, max_stable_dt: float | None
) -> None:
    """Raise :class:`SimulationError` when the sampled loop is unstable at the run's dt
    (``spectral_radius`` ρ(Φ(dt)) > 1, from :mod:`ppp_pin.analysis`) while the run
    chatters between its end stops (a joint arrived at its stops at least twice), unless
    every arrival of those joints came from a step whose command saturated that joint (a
    limit cycle of the saturated loop, bounded by its actuators, e.g. a bang-bang PD; one
    saturated sample elsewhere excuses nothing): the stops, not the loop or the actuators,
    kept the state bounded.

    Args:
        robot: the simulated robot.
        result: its :class:`~ppp_pin.sim.SimulationResult`.
        spectral_radius: ρ(Φ(dt)) of the linearised sampled loop, or None (not analysed).
        max_stable_dt: the largest stable step [s], or None.
    """
    if spectral_radius is None or not spectral_radius > 1.0:
        return
    if result.settings.joint_limits != "stop":
        return
    arrived = _arrival_rows(robot, result)
    per_joint = arrived.sum(axis=0)
    twice = np.flatnonzero(per_joint >= 2)
    if not twice.size:
        return
    rows, index = np.nonzero(arrived[:, twice])
    columns = twice[index]  # each arrival of a chattering joint: (row, joint)
    command, limit = np.asarray(result.tau_command), np.asarray(result.torque_limit)
    if (np.abs(command[rows - 1, columns]) > limit[columns]).all():
        return  # every arrival driven by a saturated actuator: a limit cycle, a result
    names = tuple(result.joint_names) or tuple(robot.joint_names)
    joints = ", ".join(f"{names[j]!r} {int(per_joint[j])} times" for j in twice)
    stable = "" if max_stable_dt is None else f", max stable dt {max_stable_dt:.4g} s"
    raise SimulationError(
        f"simulation diverged: the sampled loop is unstable at dt = {result.settings.dt} s "
        f"(spectral radius {spectral_radius:.4g} > 1{stable}) and only the end stops kept "
        f"the run bounded (arrivals at the stops: {joints}); use a smaller dt or gentler gains"
    )


def check(
    robot: Any, result: Any, before_stops: Mapping[int, tuple[float, Any]] | None = None
) -> None:
    """Raise :class:`SimulationError` if ``result`` made energy out of nothing (the module
    docstring's balance, at every row).

    Args:
        robot: the simulated :class:`~ppp_pin.robot.Robot`.
        result: its :class:`~ppp_pin.sim.SimulationResult` (settings inside).
        before_stops: row -> (kinetic energy [J], q) of the state its step reached before the
            end stops acted (:func:`energy_ledger`); None: the logged rows only.
    """
    _check_energy(robot, result, before_stops)


def settled(result: Any) -> bool:
    """Whether the run ended at rest: its joint positions q and velocities q̇ are at rest over
    the run's last window (:func:`ppp_pin.settling.at_rest`: the last 10 % of the samples, every
    joint within 1 % of its whole-run excursion around its final value, |q̇| within 1 % of its
    peak). A non-finite state is not settled."""
    return settling.at_rest(result.q, result.dq)
