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
:class:`~ppp_pin.errors.SimulationError` that names the time and the state.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np
import pinocchio as pin

from ppp_pin import _validate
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


class Controller(Protocol):
    """A sampled control law bound to its reference: what :func:`simulate` drives.

    ``reset()`` is called once before the run; then the controller is called once per sample
    with the time t [s], joint positions q, velocities q̇ and the measured end-effector force
    h_e [N] (3,), and returns the requested joint torques τ (nv,) and a mapping of signals
    to log (e.g. ``q_d``, ``x_d``, ``f_d``), each a fixed-shape array.
    """

    def reset(self) -> None: ...

    def __call__(
        self, t: float, q: np.ndarray, dq: np.ndarray, h_e: np.ndarray
    ) -> tuple[np.ndarray, Mapping[str, np.ndarray]]: ...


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
        """Number of integration steps, round(duration / dt)."""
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
        raise ValueError(
            f"torque_limit must have 1 or {robot.nv} entries, got {limit.size}"
        )
    return limit


class _Plant:
    """q̈ = ABA(q, q̇, τ − F_v q̇ − F_s sign q̇ − J_Pᵀ h_e) and the environment force."""

    def __init__(self, robot: Robot, environment: ElasticPlane | None) -> None:
        self.model = robot.model
        self.data = robot.data
        self.frame_id = robot.ee_frame_id
        self.joint_id = robot.model.frames[robot.ee_frame_id].parentJoint
        self.damping = np.asarray(robot.model.damping, dtype=float)
        self.friction = np.asarray(robot.model.friction, dtype=float)
        self.has_damping = bool(np.any(self.damping != 0))
        self.has_friction = bool(np.any(self.friction != 0))
        self.environment = environment

    def position(self, q: np.ndarray) -> np.ndarray:
        pin.forwardKinematics(self.model, self.data, q)
        return pin.updateFramePlacement(self.model, self.data, self.frame_id).translation.copy()

    def force(self, q: np.ndarray) -> np.ndarray:
        if self.environment is None:
            return np.zeros(3)
        return self.environment.force(self.position(q))

    def acceleration(self, q: np.ndarray, dq: np.ndarray, tau: np.ndarray) -> np.ndarray:
        tau_net = tau
        if self.has_damping:
            tau_net = tau_net - self.damping * dq
        if self.has_friction:
            tau_net = tau_net - self.friction * np.sign(dq)
        if self.environment is not None:
            h_e = self.force(q)
            if h_e.any():
                J = pin.computeFrameJacobian(
                    self.model, self.data, q, self.frame_id, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
                )
                tau_net = tau_net - np.asarray(J).reshape(6, -1)[:3].T @ h_e
        return pin.aba(self.model, self.data, q, dq, tau_net)


def _step(
    plant: _Plant, q: np.ndarray, dq: np.ndarray, tau: np.ndarray, dt: float, integrator: str
) -> tuple[np.ndarray, np.ndarray]:
    model = plant.model
    if integrator == "euler":
        dq_next = dq + dt * plant.acceleration(q, dq, tau)
        return pin.integrate(model, q, dq_next * dt), dq_next
    k1v = dq
    k1a = plant.acceleration(q, dq, tau)
    q2, dq2 = pin.integrate(model, q, 0.5 * dt * k1v), dq + 0.5 * dt * k1a
    k2a = plant.acceleration(q2, dq2, tau)
    q3, dq3 = pin.integrate(model, q, 0.5 * dt * dq2), dq + 0.5 * dt * k2a
    k3a = plant.acceleration(q3, dq3, tau)
    q4, dq4 = pin.integrate(model, q, dt * dq3), dq + dt * k3a
    k4a = plant.acceleration(q4, dq4, tau)
    velocity = (k1v + 2.0 * dq2 + 2.0 * dq3 + dq4) / 6.0
    return pin.integrate(model, q, dt * velocity), dq + dt * (k1a + 2 * k2a + 2 * k3a + k4a) / 6.0


class _LimitMonitor:
    def __init__(self, robot: Robot, policy: str) -> None:
        self.names = robot.joint_names
        self.lower = robot.q_lower
        self.upper = robot.q_upper
        self.policy = policy
        self.events: dict[tuple[int, str], list[float]] = {}
        self.bounded = bool(robot.nq == robot.nv)

    def check(self, t: float, q: np.ndarray, dq: np.ndarray) -> None:
        if not self.bounded:
            return
        below = q < self.lower - _LIMIT_TOL
        above = q > self.upper + _LIMIT_TOL
        if not (below.any() or above.any()):
            return
        for index in np.flatnonzero(below | above):
            side = "lower" if below[index] else "upper"
            limit = self.lower[index] if side == "lower" else self.upper[index]
            if self.policy == "error":
                raise SimulationError(
                    f"joint {self.names[index]!r} left its range at t = {t:.4f} s: "
                    f"q = {q[index]:.6g} beyond the {side} limit {limit:.6g} "
                    f"(range [{self.lower[index]:.6g}, {self.upper[index]:.6g}]); "
                    f"use joint_limits='stop' or 'record' to go on"
                )
            event = self.events.setdefault((int(index), side), [t, q[index], limit])
            worse = q[index] < event[1] if side == "lower" else q[index] > event[1]
            if worse:
                event[1] = q[index]
            if self.policy == "stop":
                q[index] = limit
                if (side == "lower" and dq[index] < 0) or (side == "upper" and dq[index] > 0):
                    dq[index] = 0.0

    def result(self) -> tuple[LimitEvent, ...]:
        return tuple(
            LimitEvent(self.names[index], float(t), float(worst), float(limit), side)
            for (index, side), (t, worst, limit) in sorted(self.events.items())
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
    limit = _torque_limit(robot, settings)
    plant = _Plant(robot, environment)
    monitor = _LimitMonitor(robot, settings.joint_limits)
    steps, step_dt = settings.steps, settings.dt
    rows = steps + 1
    t_log = np.arange(rows) * step_dt
    q_log = np.empty((rows, robot.nq))
    dq_log = np.empty((rows, robot.nv))
    tau_log = np.empty((rows, robot.nv))
    cmd_log = np.empty((rows, robot.nv))
    x_log = np.empty((rows, 3))
    h_log = np.zeros((rows, 3))
    signal_logs: dict[str, np.ndarray] = {}
    controller.reset()
    for k in range(rows):
        t = float(t_log[k])
        x = plant.position(q)
        h_e = environment.force(x) if environment is not None else np.zeros(3)
        tau_command, signals = controller(t, q.copy(), dq.copy(), h_e.copy())
        tau_command = np.asarray(tau_command, dtype=float).reshape(robot.nv)
        tau = np.minimum(np.maximum(tau_command, -limit), limit)
        q_log[k], dq_log[k], x_log[k], h_log[k] = q, dq, x, h_e
        cmd_log[k], tau_log[k] = tau_command, tau
        for key, value in signals.items():
            if k == 0:
                signal_logs[key] = np.empty((rows, *np.shape(value)))
            signal_logs[key][k] = value
        if not np.all(np.isfinite(tau_command)):
            raise SimulationError(
                f"the controller returned a non-finite torque at t = {t:.4f} s: "
                f"tau = {tau_command.tolist()} at q = {q.tolist()}, dq = {dq.tolist()}"
            )
        if k == steps:
            break
        q, dq = _step(plant, q, dq, tau, step_dt, settings.integrator)
        if not (np.all(np.isfinite(q)) and np.all(np.isfinite(dq))) or np.max(
            np.abs(dq)
        ) > _RUNAWAY_VELOCITY:
            raise SimulationError(
                f"simulation diverged at t = {t + step_dt:.4f} s: q = {q.tolist()}, "
                f"dq = {dq.tolist()} (step dt = {step_dt} s, integrator {settings.integrator!r})"
            )
        monitor.check(t + step_dt, q, dq)
    return SimulationResult(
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
