"""A fixed-step simulator of a URDF robot under a digital controller.

Semantics (those of a sampled controller with a zero-order hold, as a fixed-step Simulink
model): at each sample t_k = k dt the controller reads the robot state (t_k, q_k, q̇_k, h_e,k)
and returns a torque; the torque is saturated to ±``torque_limit`` and held over
[t_k, t_k + dt] while the plant is integrated by one step of semi-implicit Euler or classical
RK4. The controller updates its own internal states (integrators, estimates, the compliant
frame) once per sample (:mod:`ppp_pin.control.controller`).

Plant (Siciliano eq. 7.82 with the environment of :mod:`ppp_pin.sim.environment`):

.. math:: B(q)\\ddot q + C(q,\\dot q)\\dot q + F_v \\dot q + F_s \\,\\mathrm{sign}(\\dot q)
          + g(q) = \\tau - J_P^T(q) h_e

with F_v, F_s the URDF's joint damping and friction, computed by Pinocchio's ABA
(:meth:`~ppp_pin.state.RobotState.forward_dynamics`).

Joint limits (``joint_limits``):

- ``"stop"`` (default): rigid, inelastic end stops, unilateral constraints of the plant
  (:mod:`ppp_pin.sim.stops`). Events are recorded.
- ``"record"``: no end stop (the report's Simulink models had none); every excursion beyond
  the limits is recorded (first time, worst value) and the run goes on.
- ``"error"``: the first excursion raises :class:`~ppp_pin.errors.SimulationError`.

The settings and the result of a run: :mod:`ppp_pin.sim.result`.

A run whose state becomes NaN, infinite or runs away (|q̇| > 1e6) stops with a
:class:`~ppp_pin.errors.SimulationError` that names the time and the state; so does a
non-finite torque from the controller (naming its time, the torque and the state).

The checks that do not change the state run over blocks of logged rows (every 128 steps and
at the end) and raise the error the first offending row would have raised: the same time,
state and message. A runaway, a non-finite torque or a ``joint_limits="error"`` excursion is
thus found at the end of its block, after at most 127 more steps (a controller that fails on
those states is reported as the runaway). ``"stop"`` is screened every step (a runaway is
reported before an end stop would hide it), ``"record"`` events are collected from the log
after the run. The same inputs give bit-identical arrays.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
import pinocchio as pin

from ppp_pin.control.controller import Controller, as_controller
from ppp_pin.errors import DimensionError, SimulationError, SingularMatrixError
from ppp_pin.robot import Robot
from ppp_pin.sim.envelope import check as check_envelope
from ppp_pin.sim.environment import ElasticPlane
from ppp_pin.sim.result import SimulationResult, SimulationSettings
from ppp_pin.sim.stops import EndStops, LimitMonitor, unilateral, within
from ppp_pin.state import RobotState

__all__ = ["simulate", "torque_limits"]

_RUNAWAY_VELOCITY = 1e6
_CHECK_EVERY = 128  # rows between the checks of the logged states and torques


def torque_limits(robot: Robot, settings: SimulationSettings) -> np.ndarray:
    """The saturation per joint (nv,): the settings' or the URDF's effort limits (0: none)."""
    if settings.torque_limit is None:
        limit = robot.effort_limit
        return np.where(limit > 0, limit, np.inf)
    limit = np.atleast_1d(np.asarray(settings.torque_limit, dtype=float))
    if limit.size == 1:
        return np.full(robot.nv, float(limit[0]))
    if limit.size != robot.nv:
        raise ValueError(f"torque_limit must have 1 or {robot.nv} entries, got {limit.size}")
    return limit


@dataclass
class _Log:
    """The arrays of a run, one row per sample (the state of row k+1 is written by step k)."""

    t: np.ndarray
    q: np.ndarray
    dq: np.ndarray
    cmd: np.ndarray
    x: np.ndarray
    h_e: np.ndarray
    reaction: np.ndarray

    @classmethod
    def allocate(cls, robot: Robot, settings: SimulationSettings) -> _Log:
        rows = settings.steps + 1
        return cls(
            t=np.arange(rows) * settings.dt,
            q=np.empty((rows, robot.nq)),
            dq=np.empty((rows, robot.nv)),
            cmd=np.empty((rows, robot.nv)),
            x=np.empty((rows, 3)),
            h_e=np.zeros((rows, 3)),
            reaction=np.zeros((rows, robot.nv)),
        )

    def result(
        self,
        robot: Robot,
        settings: SimulationSettings,
        limit: np.ndarray,
        saturated: bool,
        environment: ElasticPlane | None,
        monitor: LimitMonitor,
        signals: dict[str, np.ndarray],
    ) -> SimulationResult:
        """The run's result: the log, τ applied (the command clipped to ±``limit`` where the
        run saturates), the settings and the limit events."""
        tau = np.minimum(np.maximum(self.cmd, -limit), limit) if saturated else self.cmd.copy()
        return SimulationResult(
            t=self.t,
            q=self.q,
            dq=self.dq,
            tau=tau,
            tau_command=self.cmd,
            x=self.x,
            h_e=self.h_e,
            signals=signals,
            settings=settings,
            torque_limit=limit,
            environment=environment,
            limit_events=monitor.result(),
            joint_names=tuple(robot.joint_names),
            joint_units=tuple(robot.joint_units),
            robot=robot,
            stop_reaction=self.reaction,
        )


class _Plant:
    """One integration step of the plant under a held torque, written into the log's next row."""

    def __init__(
        self, robot: Robot, settings: SimulationSettings, environment: ElasticPlane | None
    ) -> None:
        self.model = robot.model
        self.dt = settings.dt
        self.dt_vector = np.full(robot.nv, settings.dt)  # the same products as the scalar
        self.environment = environment
        self.additive = _additive(robot.model)
        self.stage = RobotState(robot, robot.neutral())  # RK4's intermediate states
        #: The joints at an end stop over this step (empty: none) and their signs s_i (+1 at a
        #: lower stop, −1 at an upper one), and the log's row of the reaction over the step.
        self.held: list[int] = []
        self.held_signs = np.zeros(0)
        self.reaction = np.zeros(robot.nv)
        #: ``step(state, tau, q_next, dq_next)``: (q, q̇) at t + dt from ``state`` under the
        #: held τ, written into the log's rows ``q_next``, ``dq_next``.
        self.step = self._rk4_step if settings.integrator == "rk4" else self._euler_step

    def _rk4_step(
        self, state: RobotState, tau: np.ndarray, q_next: np.ndarray, dq_next: np.ndarray
    ) -> None:
        q_next[:], dq_next[:] = self._rk4(state, tau)

    def _euler_step(
        self, state: RobotState, tau: np.ndarray, q_next: np.ndarray, dq_next: np.ndarray
    ) -> None:
        dt = self.dt_vector  # semi-implicit Euler: q̇ + dt q̈, then q + dt q̇_next
        acceleration = state.forward_dynamics(tau)
        if self.held:
            acceleration = self._held(state, acceleration, 1.0)
        np.multiply(acceleration, dt, out=dq_next)
        dq_next += state.dq
        if self.additive:
            np.multiply(dq_next, dt, out=q_next)
            q_next += state.q
        else:
            q_next[:] = pin.integrate(self.model, state.q, dq_next * dt)

    def _acceleration(
        self, q: np.ndarray, dq: np.ndarray, tau: np.ndarray, weight: float
    ) -> np.ndarray:
        """q̈ at an intermediate (q, q̇), with the environment's force there (and the stops'
        reaction, of RK4 weight ``weight``)."""
        stage = self.stage.update(q, dq, check=False)
        if self.environment is not None:
            force = self.environment.contact_force(stage.position)
            if force is not None:
                stage.set_force(force, check=False)
        acceleration = stage.forward_dynamics(tau)
        return self._held(stage, acceleration, weight) if self.held else acceleration

    def _held(self, state: RobotState, acceleration: np.ndarray, weight: float) -> np.ndarray:
        """q̈ with the reaction of the stops in :attr:`held` (module docstring), the reaction
        times ``weight`` (the integrator's weight of this evaluation) added to the row."""
        joints, signs = self.held, self.held_signs
        pressed = signs * acceleration[joints]
        if pressed.min() >= 0.0:
            return acceleration
        mu, response, active = unilateral(state.B, joints, signs, pressed)
        acceleration = acceleration + response @ mu
        acceleration[[j for j, on in zip(joints, active) if on]] = 0.0
        self.reaction[joints] += weight * signs * mu
        return acceleration

    def _rk4(self, state: RobotState, tau: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Classical RK4 from the state under the held τ."""
        model, q, dq, dt = self.model, state.q, state.dq, self.dt
        k1a = state.forward_dynamics(tau)
        if self.held:
            k1a = self._held(state, k1a, 1.0 / 6.0)
        q2, dq2 = pin.integrate(model, q, 0.5 * dt * dq), dq + 0.5 * dt * k1a
        k2a = self._acceleration(q2, dq2, tau, 2.0 / 6.0)
        q3, dq3 = pin.integrate(model, q, 0.5 * dt * dq2), dq + 0.5 * dt * k2a
        k3a = self._acceleration(q3, dq3, tau, 2.0 / 6.0)
        q4, dq4 = pin.integrate(model, q, dt * dq3), dq + dt * k3a
        k4a = self._acceleration(q4, dq4, tau, 1.0 / 6.0)
        velocity = (dq + 2.0 * dq2 + 2.0 * dq3 + dq4) / 6.0
        acceleration = (k1a + 2.0 * k2a + 2.0 * k3a + k4a) / 6.0
        return pin.integrate(model, q, dt * velocity), dq + dt * acceleration


#: Joints whose pin.integrate(q, v) is q + v, element for element (1-DoF, q in R).
_ADDITIVE_JOINTS = frozenset(
    f"JointModel{kind}"
    for kind in ("RX", "RY", "RZ", "PX", "PY", "PZ", "RevoluteUnaligned", "PrismaticUnaligned")
)


def _additive(model: pin.Model) -> bool:
    """Whether every joint of ``model`` integrates as q + v (then nq = nv)."""
    return all(joint.shortname() in _ADDITIVE_JOINTS for joint in list(model.joints)[1:])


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
    monitor: LimitMonitor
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

    def report_runaway_first(self, error: Exception, k: int, complete: int) -> None:
        """Raise the runaway earlier in the block, if any, instead of ``error``: a controller
        that failed on a runaway's state failed because of it (the step-by-step loop would
        have stopped there). Returns when there is none."""
        if error is self.raised:
            return
        try:
            self.rows(k + 1, state_rows=complete)
        except SimulationError as runaway:
            raise runaway from None

    def divergence(self, row: int) -> SimulationError:
        return SimulationError(
            f"simulation diverged at t = {float(self.t[row - 1]) + self.dt:.4f} s: "
            f"q = {self.q[row].tolist()}, dq = {self.dq[row].tolist()} "
            f"(step dt = {self.dt} s, integrator {self.integrator!r})"
        )


def _checked_command(tau: Any, nv: int, t: float) -> np.ndarray:
    """The controller's τ as a float (nv,) array, or a DimensionError naming what it gave."""
    try:
        array = np.asarray(tau, dtype=float)
    except (TypeError, ValueError) as exc:
        raise DimensionError(
            f"the controller returned {tau!r} at t = {t:.4f} s; it must return {nv} joint torques"
        ) from exc
    if array.shape != (nv,):
        raise DimensionError(
            f"the controller returned torques of shape {array.shape} at t = {t:.4f} s; "
            f"expected ({nv},)"
        )
    return array


def _signals(controller: Controller, rows: int) -> dict[str, np.ndarray]:
    """The controller's logged signals, each checked to have one row per sample."""
    signals = {key: np.asarray(value) for key, value in controller.signals().items()}
    for key, value in signals.items():
        if value.ndim == 0 or len(value) != rows:
            raise DimensionError(
                f"the controller's signal {key!r} has shape {value.shape}; it must have one "
                f"row per sample ({rows})"
            )
    return signals


def _settings(
    settings: SimulationSettings | None, keywords: Mapping[str, Any]
) -> SimulationSettings:
    """The run's settings: ``settings`` (or a configuration extending them) with ``keywords``."""
    if settings is None:
        return SimulationSettings(**keywords)
    if keywords:
        settings = dataclasses.replace(settings, **keywords)
    return settings.simulation_settings()


def simulate(
    robot: Robot,
    controller: Any,
    q0: Any,
    dq0: Any | None = None,
    *,
    settings: SimulationSettings | None = None,
    environment: ElasticPlane | None = None,
    **keywords: Any,
) -> SimulationResult:
    """Run ``controller`` on ``robot`` from (q0, q̇0) (q̇0 zero if None).

    Args:
        robot: the plant (its URDF inertias, damping, friction and effort limits).
        controller: a :class:`~ppp_pin.control.controller.Controller`, or a function
            ``f(t, q, dq, h_e) -> tau | (tau, signals)``.
        q0, dq0: initial joint positions [m or rad] and velocities.
        settings: a :class:`SimulationSettings` (an experiment's configuration is one);
            ``keywords`` (``duration=``, ``dt=``, ``integrator=``, ``torque_limit=``,
            ``joint_limits=``) build or replace its fields.
        environment: an elastic contact plane, or None for free motion.

    Returns:
        A :class:`SimulationResult`; the same inputs give bit-identical arrays.

    Raises:
        SimulationError: divergence, or a joint limit under ``joint_limits="error"``.
    """
    settings = _settings(settings, keywords)
    controller = as_controller(controller)
    state = RobotState(robot, q0, dq0)
    log, plant = _Log.allocate(robot, settings), _Plant(robot, settings, environment)
    limit = torque_limits(robot, settings)
    saturation = tuple(zip((-limit).tolist(), limit.tolist())) if np.isfinite(limit).any() else ()
    monitor = LimitMonitor(robot, settings.joint_limits)
    checks = _Checks(log.t, log.q, log.dq, log.cmd, monitor, settings.dt, settings.integrator)
    runaway = ((-_RUNAWAY_VELOCITY, _RUNAWAY_VELOCITY),) * robot.nv
    log.q[0], log.dq[0] = state.q, state.dq
    controller.reset(log.t)
    rows, nv, dt = len(log.t), robot.nv, settings.dt
    end_stops = EndStops(robot, monitor, plant) if monitor.per_step else None
    stops = end_stops.inner if end_stops is not None else ()
    step, q_log, dq_log, x_log, cmd_log = (nv,), log.q, log.dq, log.x, log.cmd
    q, dq = q_log[0], dq_log[0]  # row views: the state of row k; step k writes row k + 1
    if stops and not within(q, stops):  # a start on (or beyond) a stop: held from step 0
        end_stops.after_step(0, 0.0, q, dq, log.reaction[0])  # type: ignore[union-attr]
    k = complete = 0  # the row in progress (its state logged); the rows with their torque too
    try:
        for k in range(rows):
            t = k * dt
            state.update(q, dq, check=False)
            x_log[k] = x = state.position
            if environment is not None and (force := environment.contact_force(x)) is not None:
                log.h_e[k] = force
                state.set_force(force, check=False)
            tau = controller.command(t, state)
            if type(tau) is not np.ndarray or tau.shape != step:
                tau = _checked_command(tau, nv, t)
            cmd_log[k] = tau
            if saturation and not within(tau, saturation):
                tau = np.minimum(np.maximum(tau, -limit), limit)
            complete = k + 1
            if complete == rows:
                break
            q, dq = q_log[complete], dq_log[complete]
            if stops:
                plant.reaction = log.reaction[k]
            plant.step(state, tau, q, dq)
            if stops and not within(q, stops):  # "stop": a runaway first, else the end stop
                if not within(dq, runaway):
                    checks.rows(complete + 1, state_rows=complete)
                end_stops.after_step(complete, t + dt, q, dq, log.reaction[k])  # type: ignore[union-attr]
            elif plant.held:
                plant.held = []
            if complete % _CHECK_EVERY == 0:
                checks.rows(complete)
        checks.rows(complete)
    except Exception as error:
        checks.report_runaway_first(error, k, complete)
        if isinstance(error, SingularMatrixError):
            law = type(getattr(controller, "law", controller)).__name__
            raise SingularMatrixError(f"{law} at t = {k * dt:.4f} s: {error}") from error
        raise
    monitor.record(log.t, log.q, settings.dt)
    signals = _signals(controller, rows)
    result = log.result(robot, settings, limit, bool(saturation), environment, monitor, signals)
    before = end_stops.before if end_stops is not None else None
    check_envelope(robot, result, before)  # divergence is never a result (ppp_pin.sim.envelope)
    return result
