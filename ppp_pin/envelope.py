"""The physical envelope of a run: a state outside it is a divergence, never a result.

:func:`check` is called on every :class:`~ppp_pin.sim.SimulationResult` before it is returned,
under every joint-limit policy, and raises :class:`~ppp_pin.errors.SimulationError` naming
the time, the joint (or the contact) and the value when

- a joint moves faster than its **velocity bound** ``VELOCITY_FACTOR`` × the URDF's velocity
  limit (10×: every experiment of the report stays below 1.1× its limits; a joint whose URDF
  gives no velocity limit, 0 or ∞, has no bound here beyond the simulator's runaway check).
  The URDF's limit is what the robot's maker says its drives reach; an order of magnitude
  beyond it is not a motion of that robot but an unstable integration;
- under ``joint_limits="stop"`` a joint went beyond its limit by more than its velocity bound
  × dt within one step: the end stop puts it back and zeroes its velocity, which would hide
  the divergence, but from inside the range a step of dt moves a joint by at most
  |q̇| dt, so a larger excess means a |q̇| beyond the bound;
- an end effector **penetrates** the contact plane deeper than the energy allows: at depth d
  the spring holds ½ K d²; the robot can bring at most its kinetic energy at the velocity
  bound, T = ½ v̄ᵀ B(q) v̄, plus the work F̄ d of the largest static push along the normal that
  its torque limits hold against gravity,
  F̄ = minᵢ (τ̄ᵢ + |gᵢ(q)|) / |(J_Pᵀ n)ᵢ|, so

  .. math:: \\tfrac12 K d^2 \\le T + \\bar F d \\;\\Rightarrow\\;
            d \\le \\bar F / K + \\sqrt{(\\bar F / K)^2 + 2 T / K}

  evaluated at the deepest logged state.

:func:`settled` says whether a run ended at rest (its metrics carry it as ``settled``).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ppp_pin.errors import SimulationError

__all__ = [
    "SETTLE_TOLERANCE",
    "SETTLE_WINDOW",
    "VELOCITY_FACTOR",
    "check",
    "max_penetration",
    "settled",
    "velocity_bound",
]

VELOCITY_FACTOR = 10.0
SETTLE_WINDOW = 0.1  # the last 10 % of the run
SETTLE_TOLERANCE = 1e-2  # of the run's own motion


def velocity_bound(robot: Any) -> np.ndarray:
    """|q̇| bound per velocity coordinate [m/s or rad/s]: VELOCITY_FACTOR × the URDF's
    velocity limit, ∞ where the URDF gives none (0 or ∞)."""
    limit = np.asarray(robot.model.velocityLimit, dtype=float).reshape(-1)
    return np.where((limit > 0) & np.isfinite(limit), VELOCITY_FACTOR * limit, np.inf)


def _check_velocity(result: Any, names: tuple[str, ...], bound: np.ndarray) -> None:
    speed = np.abs(result.dq)
    over = speed > bound
    if over.any():
        row, joint = np.unravel_index(int(np.argmax(over)), over.shape)
        raise SimulationError(
            f"simulation diverged at t = {float(result.t[row]):.4f} s: joint "
            f"{names[joint]!r} moves at |dq| = {speed[row, joint]:.6g}, beyond its bound "
            f"{bound[joint]:.6g} ({VELOCITY_FACTOR:g} × the URDF's velocity limit; step dt = "
            f"{result.settings.dt} s, integrator {result.settings.integrator!r})"
        )


def _check_stops(result: Any, names: tuple[str, ...], bound: np.ndarray) -> None:
    if result.settings.joint_limits != "stop":
        return
    index = {name: i for i, name in enumerate(names)}
    for event in result.limit_events:
        tolerance = bound[index[event.joint]] * result.settings.dt
        excess = abs(event.worst_value - event.limit)
        if excess > tolerance:
            raise SimulationError(
                f"simulation diverged from t = {event.first_time:.4f} s: joint "
                f"{event.joint!r} reached {event.worst_value:.6g}, {excess:.6g} beyond its "
                f"{event.side} limit {event.limit:.6g} within one step under "
                f"joint_limits='stop' (at most {tolerance:.6g} = velocity bound × dt); the "
                f"end stop hid a runaway"
            )


def max_penetration(robot: Any, q: np.ndarray, environment: Any, torque_limit: Any) -> float:
    """The deepest penetration [m] of ``environment`` that energy allows at state q (see the
    module docstring); ∞ when a bound is missing."""
    from ppp_pin import dynamics, kinematics

    bound = velocity_bound(robot)
    if not np.isfinite(bound).all():
        return math.inf
    stiffness = float(environment.stiffness)
    normal = np.asarray(environment.normal, dtype=float)
    kinetic = 0.5 * float(bound @ dynamics.mass_matrix(robot, q) @ bound)
    lever = np.abs(kinematics.geometric_jacobian(robot, q)[:3].T @ normal)
    hold = np.asarray(torque_limit, dtype=float) + np.abs(dynamics.gravity(robot, q))
    pushing = lever > 1e-12
    force = float(np.min(hold[pushing] / lever[pushing])) if pushing.any() else 0.0
    if not math.isfinite(force):
        return math.inf
    static = force / stiffness
    return static + math.sqrt(static**2 + 2.0 * kinetic / stiffness)


def _check_contact(robot: Any, result: Any) -> None:
    environment = result.environment
    if environment is None:
        return
    normal = np.asarray(environment.normal, dtype=float)
    depth = (result.x - np.asarray(environment.rest_position, dtype=float)) @ normal
    row = int(np.argmax(depth))
    if depth[row] <= 0.0:
        return
    limit = max_penetration(robot, result.q[row], environment, result.torque_limit)
    if depth[row] > limit:
        raise SimulationError(
            f"simulation diverged at t = {float(result.t[row]):.4f} s: the end effector is "
            f"{depth[row]:.6g} m inside the contact plane (stiffness {environment.stiffness:g} "
            f"N/m), deeper than the {limit:.6g} m its energy allows (step dt = "
            f"{result.settings.dt} s, integrator {result.settings.integrator!r})"
        )


def check(robot: Any, result: Any) -> None:
    """Raise :class:`SimulationError` if ``result`` left the physical envelope of ``robot``.

    Args:
        robot: the simulated :class:`~ppp_pin.robot.Robot`.
        result: its :class:`~ppp_pin.sim.SimulationResult` (settings inside).
    """
    names = tuple(result.joint_names) or tuple(robot.joint_names)
    bound = velocity_bound(robot)
    if bound.shape != (result.dq.shape[1],):
        return  # a model whose velocity coordinates are not its joints (e.g. a free flyer)
    _check_stops(result, names, bound)
    _check_velocity(result, names, bound)
    _check_contact(robot, result)


def settled(result: Any) -> bool:
    """Whether the run ended at rest.

    Rule: over the last :data:`SETTLE_WINDOW` (10 %) of the samples, every joint's position
    stays within :data:`SETTLE_TOLERANCE` (1 %) of the run's whole excursion of that joint
    around its final value, and its |q̇| stays within 1 % of the run's peak |q̇| of that
    joint (each with a floor of 1e-9 m or rad, and 1e-9 per s, for a joint that never moved).
    A non-finite state is not settled.
    """
    q, dq = np.asarray(result.q, dtype=float), np.asarray(result.dq, dtype=float)
    if not (np.isfinite(q).all() and np.isfinite(dq).all()):
        return False
    rows = len(q)
    window = max(2, math.ceil(SETTLE_WINDOW * rows))
    excursion = np.maximum(np.ptp(q, axis=0), 1e-9)
    peak = np.maximum(np.abs(dq).max(axis=0), 1e-9)
    tail_q, tail_dq = q[-window:], dq[-window:]
    near = np.abs(tail_q - q[-1]).max(axis=0) <= SETTLE_TOLERANCE * excursion
    slow = np.abs(tail_dq).max(axis=0) <= SETTLE_TOLERANCE * peak
    return bool(near.all() and slow.all())
