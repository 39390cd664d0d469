"""A fixed-step simulator of a URDF robot under a digital controller.

Semantics (those of a sampled controller with a zero-order hold, as a fixed-step Simulink
model): at each sample t_k = k dt the controller reads the robot state (t_k, q_k, q̇_k, h_e,k)
and returns a torque; the torque is saturated to ±``torque_limit`` and held over
[t_k, t_k + dt] while the plant is integrated by one step of semi-implicit Euler or classical
RK4. The controller updates its own internal states (integrators, estimates, the compliant
frame) once per sample (:mod:`ppp_pin.control.controller`).

Plant (Siciliano eq. 7.82 with the environment of :mod:`ppp_pin.environment`):

.. math:: B(q)\\ddot q + C(q,\\dot q)\\dot q + F_v \\dot q + F_s \\,\\mathrm{sign}(\\dot q)
          + g(q) = \\tau - J_P^T(q) h_e

with F_v, F_s the URDF's joint damping and friction, computed by Pinocchio's ABA
(:meth:`~ppp_pin.state.RobotState.forward_dynamics`).

Joint limits (``joint_limits``):

- ``"stop"`` (default): rigid, inelastic end stops, unilateral constraints of the plant
  (below). Events are recorded.
- ``"record"``: no end stop (the report's Simulink models had none); every excursion beyond
  the limits is recorded (first time, worst value) and the run goes on.
- ``"error"``: the first excursion raises :class:`~ppp_pin.errors.SimulationError`.

End stops (``"stop"``). Let E be the rows e_iᵀ of the joints at a stop (q_i on its limit,
within 1e-9) and S = diag(s_i), s_i = +1 at a lower stop and −1 at an upper one (the direction
away from the stop). The stops push the joints away only: the constrained dynamics is

.. math:: B \\ddot q + n = \\tau + E^T S \\mu, \\qquad
          w = S E \\ddot q \\ge 0, \\quad \\mu \\ge 0, \\quad w^T \\mu = 0

(n = C q̇ + F_v q̇ + F_s sign q̇ + g + J_Pᵀ h_e). With the free acceleration
q̈₀ = B⁻¹(τ − n), q̈ = q̈₀ + B⁻¹EᵀSμ and the Delassus matrix D = S E B⁻¹ Eᵀ S (positive
definite), μ solves the linear complementarity problem w = S E q̈₀ + D μ: its active set is
found exactly, by trying the joints pressed into their stops first and then every other
subset (a P-matrix LCP has one solution; nv is small). A joint held this way keeps
q̈_i = 0, q̇_i = 0 and q_i on its limit; a torque that pulls it away gives μ_i = 0 and
releases it. The set of joints at a stop is fixed over a step and μ is solved at every
evaluation of q̈ (each of RK4's four stages, Euler's one).

An arrival: a step that ends beyond a stop puts the joints beyond it back on their limits
by the projection in B's metric, q⁺ = q + B⁻¹Eᵀ(E B⁻¹ Eᵀ)⁻¹(q_lim − E q) (to first order
in dt, where the joints would be had they been stopped at the instant of contact), and an
inelastic impulse P = EᵀSμ_P, the same LCP on velocities (w = S E q̇ + D μ_P ≥ 0), stops
the joints moving into their stops:

.. math:: \\dot q^+ = \\dot q - B^{-1} E^T (E B^{-1} E^T)^{-1} E \\dot q

for the joints E whose impulse is active. It leaves the generalized momentum (B q̇)_j of
every other joint unchanged and never adds energy: T⁺ = T − ½ (Eq̇)ᵀ(E B⁻¹ Eᵀ)⁻¹(E q̇).
On a diagonal B (the PPP) this is the old rule: the joint is put on its limit, its velocity
into the limit zeroed, the other joints untouched.

The reaction is recorded per joint, ``stop_reaction`` [N or N m], over the step that starts
at t (as τ): EᵀSμ averaged with the integrator's weights, plus an arrival's impulse / dt.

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
import itertools
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np
import pinocchio as pin

from ppp_pin import envelope
from ppp_pin.control.controller import Controller, as_controller
from ppp_pin.environment import ElasticPlane
from ppp_pin.errors import DimensionError, SimulationError, SingularMatrixError
from ppp_pin.robot import Robot
from ppp_pin.state import RobotState

if TYPE_CHECKING:
    import pandas as pd
    from matplotlib.figure import Figure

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
LIMIT_TOLERANCE = 1e-9
_CHECK_EVERY = 128  # rows between the checks of the logged states and torques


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


def _positive_number(name: str, value: Any) -> float:
    """A finite number > 0 (no bool), as the settings take it."""
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise ValueError(f"{name} must be a number, got {value!r}")
    if not math.isfinite(value) or value <= 0:
        raise ValueError(f"{name} must be a finite number > 0, got {value!r}")
    return float(value)


@dataclass(frozen=True)
class SimulationSettings:
    """How a run is integrated: the one settings object of :func:`simulate` and of every
    experiment's configuration (:class:`~ppp_pin.experiments.RunConfig` extends it).

    Attributes:
        duration: simulated time [s], > 0, a whole number of steps.
        dt: fixed step [s], > 0, at most ``duration`` (default 1 ms).
        integrator: ``"euler"`` (semi-implicit) or ``"rk4"``.
        joint_limits: ``"stop"``, ``"record"`` or ``"error"`` (see the module docstring).
        torque_limit: symmetric saturation [N or N m]: a number for every joint, one per
            joint, or None for the URDF's effort limits (an effort of 0 or none given: no
            saturation); ``inf`` does not saturate.
    """

    duration: float
    dt: float = 1e-3
    integrator: str = "euler"
    joint_limits: str = "stop"
    torque_limit: float | tuple[float, ...] | None = None

    def __post_init__(self) -> None:
        duration = _positive_number("duration", self.duration)
        dt = _positive_number("dt", self.dt)
        if dt > duration:
            raise ValueError(f"dt = {dt} must not exceed duration = {duration}")
        check_whole_steps(duration, dt)
        if self.integrator not in INTEGRATORS:
            raise ValueError(f"integrator must be one of {INTEGRATORS}, got {self.integrator!r}")
        if self.joint_limits not in JOINT_LIMIT_POLICIES:
            raise ValueError(
                f"joint_limits must be one of {JOINT_LIMIT_POLICIES}, got {self.joint_limits!r}"
            )
        limit = self.torque_limit
        if isinstance(limit, (list, tuple, np.ndarray)):
            values = np.asarray(limit, dtype=float).reshape(-1)
            if values.size == 0 or np.any(np.isnan(values)) or np.any(values <= 0):
                raise ValueError(f"torque_limit must be positive, got {limit!r}")
            object.__setattr__(self, "torque_limit", tuple(values.tolist()))
        elif limit is not None:
            if isinstance(limit, bool) or not isinstance(
                limit, (int, float, np.integer, np.floating)
            ):
                raise ValueError(f"torque_limit must be a number, got {limit!r}")
            if math.isnan(limit) or limit <= 0:
                raise ValueError(f"torque_limit must be a number > 0 (or inf), got {limit!r}")
            object.__setattr__(self, "torque_limit", float(limit))

    @property
    def steps(self) -> int:
        """Number of integration steps, duration / dt (a whole number, checked)."""
        return round(self.duration / self.dt)

    def simulation_settings(self) -> SimulationSettings:
        """These settings alone (for a configuration that extends them: its five fields)."""
        if type(self) is SimulationSettings:
            return self
        fields = {f.name: getattr(self, f.name) for f in dataclasses.fields(SimulationSettings)}
        return SimulationSettings(**fields)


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
        stop_reaction: the end stops' reaction torque [N or N m] over the step starting at t
            (``joint_limits="stop"``: the constraint torque EᵀSμ, an arrival's impulse / dt;
            zeros otherwise), (N, nv); None when not given.
        robot: the simulated robot (what :meth:`plot` and the notebook view draw), or None.

    A result shows itself (:mod:`ppp_pin.display`): :meth:`plot` draws its scope,
    :meth:`to_pandas` tabulates it and, in Jupyter, it displays its summary, its scope and its
    3D motion playing in the cell.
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
    robot: Robot | None = field(default=None, repr=False)
    stop_reaction: np.ndarray | None = field(default=None)

    @property
    def saturated(self) -> bool:
        """Whether the law ever asked for more than the torque limit."""
        return bool(np.any(np.abs(self.tau_command) > self.torque_limit + 1e-12))

    @property
    def saturation_fraction(self) -> float:
        """Fraction of samples where at least one joint was saturated."""
        over = np.abs(self.tau_command) > self.torque_limit + 1e-12
        return float(np.mean(np.any(over, axis=1)))

    def logged_arrays(self) -> dict[str, np.ndarray]:
        """The logged arrays by name, one row per sample (SI units, base frame): ``t``, ``q``,
        ``dq``, ``tau``, ``tau_command``, ``x``, ``h_e``, ``stop_reaction`` where an end stop
        acted, and the controller's signals."""
        out = {
            "t": self.t,
            "q": self.q,
            "dq": self.dq,
            "tau": self.tau,
            "tau_command": self.tau_command,
            "x": self.x,
            "h_e": self.h_e,
        }
        if self.stop_reaction is not None and np.any(self.stop_reaction):
            out["stop_reaction"] = self.stop_reaction  # where an end stop acted
        out.update({key: np.asarray(value) for key, value in self.signals.items()})
        return out

    def plot(self) -> Figure:
        """The scope of the run (:func:`ppp_pin.display.plot`): positions (against their
        references where the controller logged them) in the robot's joint units [m or rad],
        torques [N or N m], and the contact force [N] where there is an environment."""
        from ppp_pin import display

        return display.plot(self)

    def to_pandas(self) -> pd.DataFrame:
        """One row per sample, one column per component, named with its unit
        (:func:`ppp_pin.display.to_pandas`; needs the ``notebooks`` extra's pandas)."""
        from ppp_pin import display

        return display.to_pandas(self)

    def _repr_html_(self) -> str:
        """Jupyter's view: summary, scope and 3D motion (:func:`ppp_pin.display.html`)."""
        from ppp_pin import display

        return display.html(self)


def _torque_limit(robot: Robot, settings: SimulationSettings) -> np.ndarray:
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
        monitor: _LimitMonitor,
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
        mu, response, active = _unilateral(state.B, joints, signs, pressed)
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


def _within(values: np.ndarray, bounds: tuple[tuple[float, float], ...]) -> bool:
    """Whether every value is within its (low, high) bounds (False for NaN): the per-step
    screens of the saturation, the ``"stop"`` end stops and a runaway q̇. (Loops in floats:
    twice as fast as ``all`` over a generator for a few joints.)"""
    for value, (low, high) in zip(values.tolist(), bounds):  # noqa: SIM110
        if not low <= value <= high:
            return False
    return True


def _unilateral(
    B: np.ndarray, joints: list[int], signs: np.ndarray, pressed: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The stops' reaction μ ≥ 0 on ``joints`` (sign s_i: +1 pushes up, −1 down) for the free
    rates ``pressed`` = S E v₀ (accelerations or velocities; < 0: into the stop).

    Solves the LCP w = S E v₀ + D μ ≥ 0, μ ≥ 0, wᵀμ = 0 with D = S E B⁻¹ Eᵀ S exactly, by its
    active set: the joints pressed first, then every subset by size (D is positive definite,
    so exactly one set solves it).

    Returns:
        μ (m,), the response B⁻¹ Eᵀ S (nv, m) (v = v₀ + B⁻¹EᵀS μ) and the active set (m,).
    """
    m = len(joints)
    response = np.linalg.inv(B)[:, joints] * signs  # B⁻¹ Eᵀ S
    delassus = response[joints] * signs[:, None]  # S E B⁻¹ Eᵀ S
    if m == 1:  # one stop, pressed: μ = −w₀ / D
        return -pressed / delassus[0], response, np.ones(1, dtype=bool)
    tolerance = 1e-12 * float(np.abs(pressed).max())
    first = tuple(np.flatnonzero(pressed < 0.0).tolist())
    sets = itertools.chain(
        (first,),
        (c for size in range(1, m + 1) for c in itertools.combinations(range(m), size)),
    )
    for chosen in sets:
        active = list(chosen)
        mu = np.zeros(m)
        mu[active] = np.linalg.solve(delassus[np.ix_(active, active)], -pressed[active])
        if mu.min() >= 0.0 and (pressed + delassus @ mu).min() >= -tolerance:
            mask = np.zeros(m, dtype=bool)
            mask[active] = True
            return mu, response, mask
    raise SimulationError(  # unreachable for a positive definite B: the LCP has a solution
        f"no end-stop reaction solves the joints {joints} at rates {pressed.tolist()}"
    )


class _EndStops:
    """The ``"stop"`` policy's end stops after a step: the projection of the joints beyond a
    stop, the arrival's impulse, and the joints held over the next step (module docstring)."""

    def __init__(self, robot: Robot, monitor: _LimitMonitor, plant: _Plant) -> None:
        self.lower, self.upper = monitor.lower, monitor.upper
        self.lower_tol, self.upper_tol = monitor.lower_tol, monitor.upper_tol
        self.near_lower = self.lower + LIMIT_TOLERANCE
        self.near_upper = self.upper - LIMIT_TOLERANCE
        self.monitor, self.plant, self.dt = monitor, plant, plant.dt
        #: The per-step screen: a state within these bounds touches no stop.
        self.inner = tuple(zip(self.near_lower.tolist(), self.near_upper.tolist()))
        self.columns = np.eye(robot.nv)  # the columns e_i of Eᵀ
        #: row -> (kinetic energy [J], q) of the state its step reached before the stops acted
        #: (the evidence :func:`ppp_pin.envelope.check` weighs with the logged rows').
        self.before: dict[int, tuple[float, np.ndarray]] = {}
        self.model, self.data = robot.model, robot.model.createData()

    def after_step(
        self, row: int, t: float, q: np.ndarray, dq: np.ndarray, reaction: np.ndarray
    ) -> None:
        """Put the joints beyond a stop on it, stop the ones moving into one (the impulse / dt
        added to ``reaction``) and set the plant's held joints for the next step; the kinetic
        energy of the state before, where they act, goes to :attr:`before` [row]."""
        self.monitor.check(t, q, dq)  # the events, from the state before the stops act
        stage = self.plant.stage
        beyond = np.flatnonzero((q < self.lower_tol) | (q > self.upper_tol))
        before = (pin.computeKineticEnergy(self.model, self.data, q, dq), q.copy())
        if beyond.size:
            self.before[row] = before
            limit = np.where(q[beyond] < self.lower[beyond], self.lower[beyond], self.upper[beyond])
            response = np.linalg.solve(stage.update(q, dq, check=False).B, self.columns[:, beyond])
            q += response @ np.linalg.solve(response[beyond], limit - q[beyond])  # B⁻¹Eᵀ(EB⁻¹Eᵀ)⁻¹
            q[beyond] = limit
        at_lower, at_upper = q <= self.near_lower, q >= self.near_upper
        touching = np.flatnonzero(at_lower | at_upper)
        signs = np.where(at_lower[touching], 1.0, -1.0)
        joints = touching.tolist()
        pressed = signs * dq[joints]
        if joints and pressed.min() < 0.0:
            B = stage.update(q, dq, check=False).B
            mu, response, active = _unilateral(B, joints, signs, pressed)
            self.before[row] = before
            dq += response @ mu
            dq[[j for j, on in zip(joints, active) if on]] = 0.0
            reaction[joints] += signs * mu / self.dt
            pressed = signs * dq[joints]
        staying = pressed <= 0.0  # a joint leaving its stop is free
        self.plant.held = touching[staying].tolist()
        self.plant.held_signs = signs[staying]


class _LimitMonitor:
    """Joint-limit policy: per step for ``"stop"`` (screened by :func:`_within` with
    :attr:`_EndStops.inner`), on blocks of logged rows for ``"error"``, on the whole log after
    the run for ``"record"``."""

    def __init__(self, robot: Robot, policy: str) -> None:
        self.names = robot.joint_names
        self.lower = robot.q_lower
        self.upper = robot.q_upper
        self.policy = policy
        self.events: dict[tuple[int, str], list[float]] = {}
        self.bounded = bool(robot.nq == robot.nv)
        self.lower_tol = self.lower - LIMIT_TOLERANCE
        self.upper_tol = self.upper + LIMIT_TOLERANCE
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
    limit = _torque_limit(robot, settings)
    saturation = tuple(zip((-limit).tolist(), limit.tolist())) if np.isfinite(limit).any() else ()
    monitor = _LimitMonitor(robot, settings.joint_limits)
    checks = _Checks(log.t, log.q, log.dq, log.cmd, monitor, settings.dt, settings.integrator)
    runaway = ((-_RUNAWAY_VELOCITY, _RUNAWAY_VELOCITY),) * robot.nv
    log.q[0], log.dq[0] = state.q, state.dq
    controller.reset(log.t)
    rows, nv, dt = len(log.t), robot.nv, settings.dt
    end_stops = _EndStops(robot, monitor, plant) if monitor.per_step else None
    stops = end_stops.inner if end_stops is not None else ()
    step, q_log, dq_log, x_log, cmd_log = (nv,), log.q, log.dq, log.x, log.cmd
    q, dq = q_log[0], dq_log[0]  # row views: the state of row k; step k writes row k + 1
    if stops and not _within(q, stops):  # a start on (or beyond) a stop: held from step 0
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
            if saturation and not _within(tau, saturation):
                tau = np.minimum(np.maximum(tau, -limit), limit)
            complete = k + 1
            if complete == rows:
                break
            q, dq = q_log[complete], dq_log[complete]
            if stops:
                plant.reaction = log.reaction[k]
            plant.step(state, tau, q, dq)
            if stops and not _within(q, stops):  # "stop": a runaway first, else the end stop
                if not _within(dq, runaway):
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
    envelope.check(robot, result, before)  # divergence is never a result (ppp_pin.envelope)
    return result
