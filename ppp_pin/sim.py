"""A fixed-step simulator of a URDF robot under a digital controller.

Semantics (those of a sampled controller with a zero-order hold, as a fixed-step Simulink
model): at each sample t_k = k dt the controller reads (t_k, q_k, q̇_k, h_e,k) and returns a
torque; the torque is saturated to ±``torque_limit`` and held over [t_k, t_k + dt] while the
plant is integrated by one step of semi-implicit Euler or classical RK4. The controller
updates its own internal states (integrators, estimates, the compliant frame) once per
sample.

Plant (Siciliano eq. 7.82 with the environment of :mod:`ppp_pin.environment`):

.. math:: B(q)\\ddot q + C(q,\\dot q)\\dot q + F_v \\dot q + F_s \\,\\mathrm{sign}(\\dot q)
          + g(q) = \\tau - J_P^T(q) h_e

with F_v, F_s the URDF's joint damping and friction, computed by Pinocchio's ABA.

Joint limits (``joint_limits``):

- ``"stop"`` (default): a rigid, inelastic end stop. After a step that leaves the range the
  joint is put back on its limit and its velocity into the limit is zeroed. Events are recorded.
- ``"record"``: no end stop (the report's Simulink models had none); every excursion beyond
  the limits is recorded (first time, worst value) and the run goes on.
- ``"error"``: the first excursion raises :class:`~ppp_pin.errors.SimulationError`.

A run whose state becomes NaN, infinite or runs away (|q̇| > 1e6) stops with a
:class:`~ppp_pin.errors.SimulationError` that names the time and the state; so does a
non-finite torque from the controller (naming its time, the torque and the state).

Cost: the checks that do not change the state are vectorised over blocks of logged rows
(every 128 steps and at the end) and raise the error the first offending row would have
raised step by step: the same time, state and message. A runaway, a non-finite torque or a
``joint_limits="error"`` excursion is found at the end of its block: the run has then gone on
for at most 127 more steps (numpy may warn about the overflowing values meanwhile; a
controller that fails on them is reported as the runaway). ``"stop"`` is screened every step
(a runaway is reported before an end stop would hide it), ``"record"`` events are collected
from the log after the run. A controller with the optional methods of :class:`Controller`
(``command`` and ``signals_at``) is called for its torque only and its
signals are computed after the run. The same inputs give bit-identical arrays.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np
import pinocchio as pin

from ppp_pin import _validate, envelope
from ppp_pin.environment import ElasticPlane
from ppp_pin.errors import SimulationError
from ppp_pin.robot import Robot

__all__ = [
    "INTEGRATORS",
    "JOINT_LIMIT_POLICIES",
    "Controller",
    "LimitEvent",
    "SimulationResult",
    "SimulationSettings",
    "simulate",
]

INTEGRATORS = ("euler", "rk4")
JOINT_LIMIT_POLICIES = ("stop", "record", "error")
_RUNAWAY_VELOCITY = 1e6
_LIMIT_TOL = 1e-9
_CHECK_EVERY = 128  # rows between the vectorised checks of the logged states and torques


class Controller(Protocol):
    """A sampled control law bound to its reference: what :func:`simulate` drives.

    ``reset()`` is called once before the run; then the controller is called once per sample
    with the time t [s], joint positions q, velocities q̇ and the measured end-effector force
    h_e [N] (3,) (copies: the controller may keep or change them), and returns the requested
    joint torques τ (nv,) and a mapping of signals to log (e.g. ``q_d``, ``x_d``, ``f_d``),
    each a fixed-shape array.

    Optional (e.g. :class:`~ppp_pin.control.joint.JointTracking`): both methods

    - ``command(t, q, dq, h_e) -> tau``: the τ (nv,) float array ``self(t, q, dq, h_e)``
      returns, with the same update of the controller's internal state, without the signals;
      its arguments are the simulator's own arrays, to be read, not changed or kept;
    - ``signals_at(t) -> {name: array}``: the signals ``self`` would have logged at every
      sample of the run, ``t`` (N,) their times, each (N, ...): functions of t, or values a
      controller with internal state kept while ``command`` ran since ``reset()``;

    and, optionally with them, ``prepare(t) -> None``: called once after ``reset()`` with
    every sample time of the run, ``t`` (N,), e.g. to evaluate a reference at all of them at
    once; ``command`` is then called at those times; and ``uses_kinematics(robot) -> bool``:
    whether ``command`` takes a fifth argument ``kinematics = (x_e, J_P, contact)``: the
    end-effector position (3,) and the position rows (3, nv) of its LOCAL_WORLD_ALIGNED
    Jacobian at q, computed by the simulator for ``robot`` in the same pass as the logged x,
    and the contact torque J_Pᵀ h_e (nv,) it applies to the plant (None out of contact), when
    they are what the controller's own pass would give.

    Then :func:`simulate` calls ``prepare``, ``command`` each sample and ``signals_at`` once
    after the run; the arrays are those of the per-sample protocol, bit for bit.
    """

    def reset(self) -> None: ...

    def __call__(
        self, t: float, q: np.ndarray, dq: np.ndarray, h_e: np.ndarray
    ) -> tuple[np.ndarray, Mapping[str, np.ndarray]]: ...


def check_whole_steps(duration: float, dt: float) -> None:
    """Refuse a duration [s] that is not a whole number of steps dt [s] (a run of round(·)
    steps would simulate, and record, another duration than the one asked for)."""
    steps = duration / dt
    if abs(steps - round(steps)) > 1e-9 * steps:
        shorter, longer = math.floor(steps) * dt, math.ceil(steps) * dt
        raise ValueError(
            f"duration = {duration} s is not a whole number of steps dt = {dt} s "
            f"({steps:.6g} steps); nearest valid durations: {shorter:.10g} s or "
            f"{longer:.10g} s"
        )


@dataclass(frozen=True)
class SimulationSettings:
    """How a run is integrated.

    Attributes:
        duration: simulated time [s], > 0.
        dt: fixed step [s], > 0 (default 1 ms).
        integrator: ``"euler"`` (semi-implicit) or ``"rk4"``.
        torque_limit: symmetric saturation [N or N m] per joint; None takes the URDF's effort
            limits; ``inf`` entries do not saturate.
        joint_limits: ``"stop"``, ``"record"`` or ``"error"`` (see the module docstring).
    """

    duration: float
    dt: float = 1e-3
    integrator: str = "euler"
    torque_limit: tuple[float, ...] | None = None
    joint_limits: str = "stop"

    def __post_init__(self) -> None:
        duration = _validate.positive_scalar("duration", self.duration)
        dt = _validate.positive_scalar("dt", self.dt)
        if dt > duration:
            raise ValueError(f"dt = {dt} s must not exceed duration = {duration} s")
        check_whole_steps(duration, dt)
        if self.integrator not in INTEGRATORS:
            raise ValueError(f"integrator must be one of {INTEGRATORS}, got {self.integrator!r}")
        if self.joint_limits not in JOINT_LIMIT_POLICIES:
            raise ValueError(
                f"joint_limits must be one of {JOINT_LIMIT_POLICIES}, got {self.joint_limits!r}"
            )
        if self.torque_limit is not None:
            limit = np.asarray(self.torque_limit, dtype=float).reshape(-1)
            if limit.size == 0 or np.any(np.isnan(limit)) or np.any(limit <= 0):
                raise ValueError(f"torque_limit must be positive, got {self.torque_limit!r}")
            object.__setattr__(self, "torque_limit", tuple(float(v) for v in limit))
        object.__setattr__(self, "duration", duration)
        object.__setattr__(self, "dt", dt)

    @property
    def steps(self) -> int:
        """Number of integration steps, duration / dt (a whole number, checked)."""
        return round(self.duration / self.dt)


@dataclass(frozen=True)
class LimitEvent:
    """A joint that left its range: first time [s], worst value, and the limit it crossed."""

    joint: str
    first_time: float
    worst_value: float
    limit: float
    side: str  # "lower" or "upper"

    def to_dict(self) -> dict[str, Any]:
        return {
            "joint": self.joint,
            "first_time": self.first_time,
            "worst_value": self.worst_value,
            "limit": self.limit,
            "side": self.side,
            "excess": abs(self.worst_value - self.limit),
        }


@dataclass(frozen=True, eq=False)
class SimulationResult:
    """Arrays of one run, a row per sample, and every parameter that made them.

    Attributes:
        t: sample times [s], (N,), N = steps + 1 (the final state is logged too).
        q, dq: joint positions [m or rad] and velocities, (N, nv).
        tau: torque applied over the step starting at t (after saturation), (N, nv).
        tau_command: torque the law asked for (before saturation), (N, nv).
        x: end-effector position in the base frame [m], (N, 3).
        h_e: force the end effector exerts on the environment [N], (N, 3).
        signals: the controller's logged signals (``q_d``, ``x_d``, ``f_d``, ...), (N, ...).
        settings: the :class:`SimulationSettings` of the run.
        torque_limit: the saturation used, (nv,).
        environment: the contact plane, or None.
        limit_events: joints that left their range, per joint and side.
        joint_names: names of the moving joints.
        joint_units: ``"m"`` (prismatic) or ``"rad"`` per velocity coordinate.
    """

    t: np.ndarray
    q: np.ndarray
    dq: np.ndarray
    tau: np.ndarray
    tau_command: np.ndarray
    x: np.ndarray
    h_e: np.ndarray
    signals: Mapping[str, np.ndarray]
    settings: SimulationSettings
    torque_limit: np.ndarray
    environment: ElasticPlane | None
    limit_events: tuple[LimitEvent, ...] = field(default=())
    joint_names: tuple[str, ...] = field(default=())
    joint_units: tuple[str, ...] = field(default=())

    @property
    def saturated(self) -> bool:
        """Whether the law ever asked for more than the torque limit."""
        return bool(np.any(np.abs(self.tau_command) > self.torque_limit + 1e-12))

    @property
    def saturation_fraction(self) -> float:
        """Fraction of samples where at least one joint was saturated."""
        over = np.abs(self.tau_command) > self.torque_limit + 1e-12
        return float(np.mean(np.any(over, axis=1)))


def _torque_limit(robot: Robot, settings: SimulationSettings) -> np.ndarray:
    if settings.torque_limit is None:
        limit = robot.effort_limit
        return np.where(limit > 0, limit, np.inf)
    limit = np.asarray(settings.torque_limit, dtype=float)
    if limit.size == 1:
        return np.full(robot.nv, float(limit[0]))
    if limit.size != robot.nv:
        raise ValueError(f"torque_limit must have 1 or {robot.nv} entries, got {limit.size}")
    return limit


#: The ``contact`` of :meth:`_Plant.acceleration` when the plant is to compute it at q.
_AT_Q: Any = object()


class _Plant:
    """q̈ = ABA(q, q̇, τ − F_v q̇ − F_s sign q̇ − J_Pᵀ h_e) and the environment force."""

    def __init__(self, robot: Robot, environment: ElasticPlane | None) -> None:
        self.model = robot.model
        self.data = robot.data
        self.frame_id = robot.ee_frame_id
        self.world = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
        self.damping = np.asarray(robot.model.damping, dtype=float)
        self.friction = np.asarray(robot.model.friction, dtype=float)
        self.has_damping = bool(np.any(self.damping != 0))
        self.has_friction = bool(np.any(self.friction != 0))
        self.environment = environment

    def position(self, q: np.ndarray) -> np.ndarray:
        pin.forwardKinematics(self.model, self.data, q)
        return pin.updateFramePlacement(self.model, self.data, self.frame_id).translation.copy()

    def position_jacobian(self, q: np.ndarray) -> np.ndarray:
        """J_P (3, nv), the position rows of the end effector's Jacobian in LOCAL_WORLD_ALIGNED;
        the frame placement at q is left in data."""
        J = pin.computeFrameJacobian(self.model, self.data, q, self.frame_id, self.world)
        return J[:3] if J.ndim == 2 else J.reshape(6, 1)[:3]  # eigenpy gives (6,) for nv = 1

    def contact_torque(
        self, q: np.ndarray, h_e: np.ndarray | None, J_P: np.ndarray | None = None
    ) -> np.ndarray | None:
        """J_Pᵀ h_e (nv,) for the force h_e [N] at q (None out of contact: None);
        ``J_P`` at q if already known."""
        if h_e is None:
            return None
        return (self.position_jacobian(q) if J_P is None else J_P).T.dot(h_e)

    def net_torque(self, dq: np.ndarray, tau: np.ndarray, contact: np.ndarray | None) -> np.ndarray:
        """τ − F_v q̇ − F_s sign q̇ − ``contact`` (J_Pᵀ h_e, or None out of contact)."""
        if self.has_damping:
            tau = tau - self.damping * dq
        if self.has_friction:
            tau = tau - self.friction * np.sign(dq)
        if contact is not None:
            tau = tau - contact
        return tau

    def acceleration(
        self, q: np.ndarray, dq: np.ndarray, tau: np.ndarray, contact: Any = _AT_Q
    ) -> np.ndarray:
        """q̈ at (q, q̇) under τ; ``contact`` is J_Pᵀ h_e at q if already known (None out of
        contact), else computed here."""
        if contact is _AT_Q:
            environment = self.environment
            h_e = None if environment is None else environment._contact(self.position(q))
            contact = self.contact_torque(q, h_e)
        return pin.aba(self.model, self.data, q, dq, self.net_torque(dq, tau, contact))


def _rk4_step(
    plant: _Plant,
    q: np.ndarray,
    dq: np.ndarray,
    tau: np.ndarray,
    dt: np.ndarray,
    contact: np.ndarray | None,
) -> tuple[np.ndarray, np.ndarray]:
    """One classical RK4 step from (q, q̇) under the held τ; ``dt`` is the step [s] as an
    (nv,) array, ``contact`` J_Pᵀ h_e at q (None out of contact)."""
    model = plant.model
    k1v = dq
    k1a = plant.acceleration(q, dq, tau, contact)
    q2, dq2 = pin.integrate(model, q, 0.5 * dt * k1v), dq + 0.5 * dt * k1a
    k2a = plant.acceleration(q2, dq2, tau)
    q3, dq3 = pin.integrate(model, q, 0.5 * dt * dq2), dq + 0.5 * dt * k2a
    k3a = plant.acceleration(q3, dq3, tau)
    q4, dq4 = pin.integrate(model, q, dt * dq3), dq + dt * k3a
    k4a = plant.acceleration(q4, dq4, tau)
    velocity = (k1v + 2.0 * dq2 + 2.0 * dq3 + dq4) / 6.0
    return pin.integrate(model, q, dt * velocity), dq + dt * (k1a + 2 * k2a + 2 * k3a + k4a) / 6.0


#: Joints whose pin.integrate(q, v) is q + v, element for element (1-DoF, q in R).
_ADDITIVE_JOINTS = frozenset(
    f"JointModel{kind}"
    for kind in ("RX", "RY", "RZ", "PX", "PY", "PZ", "RevoluteUnaligned", "PrismaticUnaligned")
)


def _additive(model: pin.Model) -> bool:
    """Whether every joint of ``model`` integrates as q + v (then nq = nv)."""
    return all(joint.shortname() in _ADDITIVE_JOINTS for joint in list(model.joints)[1:])


def _within(values: np.ndarray, bounds: tuple[tuple[float, float], ...]) -> bool:
    """Whether every value is within its (low, high) bounds (False for NaN): the per-step
    screens of the saturation, the ``"stop"`` end stops and a runaway q̇. (Loops in floats:
    twice as fast as ``all`` over a generator for a few joints.)"""
    for value, (low, high) in zip(values.tolist(), bounds):  # noqa: SIM110
        if not low <= value <= high:
            return False
    return True


class _LimitMonitor:
    """Joint-limit policy: per step for ``"stop"`` (screened by :func:`_within` with ``bounds``),
    on blocks of logged rows for ``"error"``, on the whole log after the run for ``"record"``."""

    def __init__(self, robot: Robot, policy: str) -> None:
        self.names = robot.joint_names
        self.lower = robot.q_lower
        self.upper = robot.q_upper
        self.policy = policy
        self.events: dict[tuple[int, str], list[float]] = {}
        self.bounded = bool(robot.nq == robot.nv)
        self.lower_tol = self.lower - _LIMIT_TOL
        self.upper_tol = self.upper + _LIMIT_TOL
        self.bounds = tuple(zip(self.lower_tol.tolist(), self.upper_tol.tolist()))
        self.per_step = self.bounded and policy == "stop"

    def _error(self, t: float, q: np.ndarray, index: int, side: str) -> SimulationError:
        limit = self.lower[index] if side == "lower" else self.upper[index]
        return SimulationError(
            f"joint {self.names[index]!r} left its range at t = {t:.4f} s: "
            f"q = {q[index]:.6g} beyond the {side} limit {limit:.6g} "
            f"(range [{self.lower[index]:.6g}, {self.upper[index]:.6g}]); "
            f"use joint_limits='stop' or 'record' to go on"
        )

    def check(self, t: float, q: np.ndarray, dq: np.ndarray) -> None:
        if not self.bounded:
            return
        below = q < self.lower_tol
        above = q > self.upper_tol
        if not (below.any() or above.any()):
            return
        for index in np.flatnonzero(below | above):
            side = "lower" if below[index] else "upper"
            limit = self.lower[index] if side == "lower" else self.upper[index]
            if self.policy == "error":
                raise self._error(t, q, index, side)
            event = self.events.setdefault((int(index), side), [t, q[index], limit])
            worse = q[index] < event[1] if side == "lower" else q[index] > event[1]
            if worse:
                event[1] = q[index]
            if self.policy == "stop":
                q[index] = limit
                if (side == "lower" and dq[index] < 0) or (side == "upper" and dq[index] > 0):
                    dq[index] = 0.0

    def outside(self, q_rows: np.ndarray) -> np.ndarray:
        """Per row of ``q_rows``, whether a joint is beyond its limits (the rows' policy check)."""
        if not self.bounded or self.policy != "error":
            return np.zeros(len(q_rows), dtype=bool)
        return ((q_rows < self.lower_tol) | (q_rows > self.upper_tol)).any(axis=1)

    def error_at(self, t: float, q: np.ndarray) -> SimulationError:
        """The ``"error"`` policy's exception for the state q at time t."""
        index = int(np.flatnonzero((q < self.lower_tol) | (q > self.upper_tol))[0])
        return self._error(t, q, index, "lower" if q[index] < self.lower_tol[index] else "upper")

    def record(self, t: np.ndarray, q_rows: np.ndarray, dt: float) -> None:
        """The ``"record"`` events of a whole run from its logged rows (row 0, q0, excluded).

        The same events as a per-step check after each step would record: first time
        t_(r-1) + dt, the worst value beyond the limit.
        """
        if not self.bounded or self.policy != "record":
            return
        for index in range(q_rows.shape[1]):
            column = q_rows[1:, index]
            for side, beyond in (
                ("lower", column < self.lower_tol[index]),
                ("upper", column > self.upper_tol[index]),
            ):
                rows = np.flatnonzero(beyond)
                if rows.size:
                    limit = self.lower[index] if side == "lower" else self.upper[index]
                    worst = column[rows].min() if side == "lower" else column[rows].max()
                    self.events[(index, side)] = [float(t[rows[0]]) + dt, worst, limit]

    def result(self) -> tuple[LimitEvent, ...]:
        return tuple(
            LimitEvent(self.names[index], float(t), float(worst), float(limit), side)
            for (index, side), (t, worst, limit) in sorted(self.events.items())
        )


@dataclass
class _Checks:
    """The divergence, torque and joint-limit checks of the logged rows, a block at a time.

    Each row r is checked as the per-step loop would: its state (r ≥ 1: finite, |q̇| ≤ 1e6),
    then the joint limits (``"error"``), then the torque the law asked for (finite); the first
    failure raises the same :class:`SimulationError`, naming the same time and state.
    """

    t: np.ndarray
    q: np.ndarray
    dq: np.ndarray
    cmd: np.ndarray
    monitor: _LimitMonitor
    dt: float
    integrator: str
    checked: int = 0
    raised: SimulationError | None = None  # the error the checks raised, if they did

    def rows(self, stop: int, state_rows: int | None = None) -> None:
        """Check rows [checked, stop); with ``state_rows`` only the states of the rows past it."""
        start, full = self.checked, stop if state_rows is None else state_rows
        q, dq = self.q[start:stop], self.dq[start:stop]
        diverged = ~(np.isfinite(q).all(axis=1) & np.isfinite(dq).all(axis=1))
        diverged |= np.abs(dq).max(axis=1) > _RUNAWAY_VELOCITY
        beyond = self.monitor.outside(q)
        bad_torque = np.zeros(stop - start, dtype=bool)
        bad_torque[: full - start] = ~np.isfinite(self.cmd[start:full]).all(axis=1)
        if start == 0:
            diverged[0] = beyond[0] = False
        failed = diverged | beyond | bad_torque
        if failed.any():
            row = start + int(np.argmax(failed))
            if diverged[row - start]:
                self.raised = self.divergence(row)
            elif beyond[row - start]:
                self.raised = self.monitor.error_at(float(self.t[row - 1]) + self.dt, self.q[row])
            else:
                self.raised = SimulationError(
                    f"the controller returned a non-finite torque at t = "
                    f"{float(self.t[row]):.4f} s: tau = {self.cmd[row].tolist()} at "
                    f"q = {self.q[row].tolist()}, dq = {self.dq[row].tolist()}"
                )
            raise self.raised
        self.checked = full

    def divergence(self, row: int) -> SimulationError:
        return SimulationError(
            f"simulation diverged at t = {float(self.t[row - 1]) + self.dt:.4f} s: "
            f"q = {self.q[row].tolist()}, dq = {self.dq[row].tolist()} "
            f"(step dt = {self.dt} s, integrator {self.integrator!r})"
        )


def simulate(
    robot: Robot,
    controller: Controller,
    q0: Any,
    dq0: Any | None = None,
    *,
    duration: float,
    dt: float = 1e-3,
    integrator: str = "euler",
    torque_limit: Any = None,
    joint_limits: str = "stop",
    environment: ElasticPlane | None = None,
) -> SimulationResult:
    """Run ``controller`` on ``robot`` from (q0, q̇0) for ``duration`` seconds.

    Args:
        robot: the plant (its URDF inertias, damping, friction and effort limits).
        controller: see :class:`Controller`.
        q0, dq0: initial joint positions [m or rad] and velocities (default zero).
        duration, dt, integrator, torque_limit, joint_limits: see :class:`SimulationSettings`.
        environment: an elastic contact plane, or None for free motion.

    Returns:
        A :class:`SimulationResult`; the same inputs give bit-identical arrays.

    Raises:
        SimulationError: divergence, or a joint limit under ``joint_limits="error"``.
    """
    if torque_limit is not None and np.ndim(torque_limit) == 0:
        torque_limit = (float(torque_limit),)
    settings = SimulationSettings(
        duration=duration,
        dt=dt,
        integrator=integrator,
        torque_limit=None if torque_limit is None else tuple(np.ravel(torque_limit)),
        joint_limits=joint_limits,
    )
    q = _validate.vector("q0", q0, robot.nq).copy()
    dq = np.zeros(robot.nv) if dq0 is None else _validate.vector("dq0", dq0, robot.nv).copy()
    nv = robot.nv
    limit = _torque_limit(robot, settings)
    saturate = bool(np.isfinite(limit).any())
    lowest = -limit
    plant = _Plant(robot, environment)
    model, data, frame_id = plant.model, plant.data, plant.frame_id
    monitor = _LimitMonitor(robot, settings.joint_limits)
    steps, step_dt, integrator = settings.steps, settings.dt, settings.integrator
    dt = np.full(nv, step_dt)
    rows = steps + 1
    t_log = np.arange(rows) * step_dt
    q_log = np.empty((rows, robot.nq))
    dq_log = np.empty((rows, nv))
    cmd_log = np.empty((rows, nv))
    x_log = np.empty((rows, 3))
    h_log = np.zeros((rows, 3))
    # The state lives in the log: q and dq are views of its rows, each step writes the next.
    q_log[0], dq_log[0] = q, dq
    q, dq = q_log[0], dq_log[0]
    signal_logs: dict[str, np.ndarray] = {}
    checks = _Checks(t_log, q_log, dq_log, cmd_log, monitor, step_dt, integrator)
    command = getattr(controller, "command", None)
    signals_at = getattr(controller, "signals_at", None)
    fast = callable(command) and callable(signals_at)
    uses_kinematics = getattr(controller, "uses_kinematics", None)
    shared = fast and callable(uses_kinematics) and bool(uses_kinematics(robot))  # type: ignore[misc]
    J_P = None
    no_force = np.zeros(3)
    no_force.setflags(write=False)
    h_e = no_force
    controller.reset()
    prepare = getattr(controller, "prepare", None)
    if fast and callable(prepare):
        prepare(t_log)
    # Semi-implicit Euler is written out in the loop (RK4 goes through _rk4_step); Pinocchio's
    # functions are locals. q + dt q̇ is pin.integrate's own sum for 1-DoF revolute and
    # prismatic joints, written into the next row in place.
    euler = integrator == "euler"
    additive = _additive(model)
    damping, friction = plant.has_damping, plant.has_friction  # the plain case calls nothing
    kinematics, place, aba, integrate = (
        pin.forwardKinematics,
        pin.updateFramePlacement,
        pin.aba,
        pin.integrate,
    )
    position_jacobian = plant.position_jacobian
    contact_at = None if environment is None else environment._contact
    bounds = monitor.bounds if monitor.per_step else ()
    runaway = ((-_RUNAWAY_VELOCITY, _RUNAWAY_VELOCITY),) * nv
    limits = tuple(zip(lowest.tolist(), limit.tolist()))
    multiply, add, minimum, maximum = np.multiply, np.add, np.minimum, np.maximum
    k = complete = 0  # the row in progress (its state logged); rows with their torque too
    try:
        for start in range(0, rows, _CHECK_EVERY):
            for k in range(start, min(start + _CHECK_EVERY, rows)):
                t = k * step_dt
                if shared:  # one pass: x_e and J_P for the log, the law and the contact
                    J_P = position_jacobian(q)
                    x_log[k] = place(model, data, frame_id).translation
                    x_e = x_log[k]
                else:
                    kinematics(model, data, q)
                    x_e = x_log[k] = place(model, data, frame_id).translation
                contact_torque = None  # J_Pᵀ h_e, None out of contact
                if contact_at is not None:
                    h_e = contact_at(x_e)
                    if h_e is None:
                        h_e = no_force
                    else:
                        h_log[k] = h_e
                        contact_torque = plant.contact_torque(q, h_e, J_P)
                if shared:
                    kinematics_k = (x_e, J_P, contact_torque)
                    tau_command = command(t, q, dq, h_e, kinematics_k)  # type: ignore[misc]
                elif fast:
                    tau_command = command(t, q, dq, h_e)  # type: ignore[misc]
                else:
                    tau_command, signals = controller(t, q.copy(), dq.copy(), h_e.copy())
                    tau_command = np.asarray(tau_command, dtype=float).reshape(nv)
                    for key, value in signals.items():
                        if k == 0:
                            signal_logs[key] = np.empty((rows, *np.shape(value)))
                        signal_logs[key][k] = value
                cmd_log[k] = tau_command
                if saturate and not _within(tau_command, limits):
                    tau = minimum(maximum(tau_command, lowest), limit)
                else:
                    tau = tau_command
                complete = k + 1
                if k == steps:
                    break
                if euler:  # q̇ + dt q̈, then q + dt q̇_next
                    if damping or friction or contact_torque is not None:
                        tau = plant.net_torque(dq, tau, contact_torque)
                    dq_next = multiply(aba(model, data, q, dq, tau), dt, dq_log[k + 1])
                    dq_next += dq
                    if additive:
                        q = add(q, dq_next * dt, q_log[k + 1])
                    else:
                        q_log[k + 1] = integrate(model, q, dq_next * dt)
                        q = q_log[k + 1]
                    dq = dq_next
                else:
                    step = _rk4_step(plant, q, dq, tau, dt, contact_torque)
                    q_log[k + 1], dq_log[k + 1] = step
                    q, dq = q_log[k + 1], dq_log[k + 1]
                if bounds and not _within(q, bounds):  # "stop": a runaway, else the stop
                    if not _within(dq, runaway):
                        checks.rows(k + 2, state_rows=k + 1)
                    monitor.check(t + step_dt, q, dq)
            checks.rows(complete)
    except Exception as error:
        # A runaway earlier in the block is the cause of a controller's failure on its state:
        # it is reported first (as the step-by-step loop would have stopped there).
        if error is not checks.raised:
            try:
                checks.rows(k + 1, state_rows=complete)
            except SimulationError as runaway:
                raise runaway from None
        raise
    tau_log = np.minimum(np.maximum(cmd_log, lowest), limit) if saturate else cmd_log.copy()
    monitor.record(t_log, q_log, step_dt)
    if fast:
        signal_logs = {key: np.asarray(value) for key, value in signals_at(t_log).items()}  # type: ignore[misc]
    result = SimulationResult(
        t=t_log,
        q=q_log,
        dq=dq_log,
        tau=tau_log,
        tau_command=cmd_log,
        x=x_log,
        h_e=h_log,
        signals=signal_logs,
        settings=settings,
        torque_limit=limit,
        environment=environment,
        limit_events=monitor.result(),
        joint_names=tuple(robot.joint_names),
        joint_units=tuple(robot.joint_units),
    )
    envelope.check(robot, result)  # divergence is never a result (ppp_pin.envelope)
    return result
