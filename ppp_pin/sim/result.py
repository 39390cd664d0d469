"""What a run is given and what it gives: :class:`SimulationSettings` (duration, step,
integrator, joint-limit policy, saturation) and :class:`SimulationResult` (the logged arrays
and every parameter that made them), with :class:`LimitEvent` (a joint that left its range).
:func:`ppp_pin.sim.simulate` takes the one and returns the other. :class:`Run` is what the
outputs read of a run (an experiment's result).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Protocol

import numpy as np

from ppp_pin import _shown
from ppp_pin.robot import Robot
from ppp_pin.sim.environment import ElasticPlane

if TYPE_CHECKING:
    import pandas as pd
    from matplotlib.figure import Figure

__all__ = [
    "INTEGRATORS",
    "JOINT_LIMIT_POLICIES",
    "LimitEvent",
    "Run",
    "SimulationResult",
    "SimulationSettings",
    "check_whole_steps",
]

INTEGRATORS = ("euler", "rk4")
JOINT_LIMIT_POLICIES = ("stop", "record", "error")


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

    A result shows itself as the experiments' result of it (:meth:`shown`, through
    :mod:`ppp_pin._shown`: the simulation imports nothing of the outputs): :meth:`plot` draws its
    scope, :meth:`to_pandas` tabulates it and, in Jupyter, it displays its summary, its scope
    and its 3D motion playing in the cell.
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

    def shown(self) -> Any:
        """The run as it is shown: the experiments' result of a bare simulation, named
        ``simulate`` (:func:`ppp_pin.experiments.result.result_of`), whose scope, table and
        notebook view :meth:`plot`, :meth:`to_pandas` and Jupyter give."""
        return _shown.shown(self)

    def plot(self) -> Figure:
        """The scope of the run (:func:`ppp_pin.display.plot`): positions (against their
        references where the controller logged them) in the robot's joint units [m or rad],
        torques [N or N m], and the contact force [N] where there is an environment."""
        return self.shown().plot()

    def to_pandas(self) -> pd.DataFrame:
        """One row per sample, one column per component, named with its unit
        (:func:`ppp_pin.display.to_pandas`; needs the ``notebooks`` extra's pandas)."""
        return self.shown().to_pandas()

    def _repr_html_(self) -> str:
        """Jupyter's view: summary, scope and 3D motion (:func:`ppp_pin.display.html`)."""
        return self.shown()._repr_html_()


class Run(Protocol):
    """One run as the outputs read it: what :class:`ppp_pin.experiments.ExperimentResult` holds.
    The outputs (:mod:`ppp_pin.plotting`, :mod:`ppp_pin.run_summary`, :mod:`ppp_pin.display`,
    :mod:`ppp_pin.viewer`) take any object with these attributes, so that they sit between the
    simulation and the experiments and import nothing of the experiments.

    Attributes:
        spec: its ``name``, report ``section``, ``figures`` and ``title``.
        robot: the robot's name; ``robot_load``: the keyword arguments of
            :func:`ppp_pin.robot.load_robot` that rebuild it (None: the packaged PPP).
        sim: the simulation's arrays (:class:`~ppp_pin.sim.SimulationResult`).
        controller: the law and its gains; ``config``: the configuration it ran with;
            ``environment``: the contact plane's parameters (None: free motion).
        setup: a derived set-up's rule (None: the report's); ``notes``, ``metrics``,
            ``arrays``: what the run adds to the simulation.
    """

    spec: Any
    robot: str
    sim: SimulationResult
    controller: Mapping[str, Any]
    config: Any
    environment: Mapping[str, Any] | None
    metrics: Mapping[str, Any]
    notes: tuple[str, ...]
    arrays: Mapping[str, np.ndarray]
    robot_load: Mapping[str, Any] | None
    setup: Mapping[str, Any] | None

    @property
    def name(self) -> str: ...

    @property
    def title(self) -> str: ...

    def npz_arrays(self) -> dict[str, np.ndarray]: ...
