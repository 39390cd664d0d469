"""The experiment's specification and its configuration: :class:`ExperimentSpec` (a named
experiment of the registry), :class:`RunConfig` (the simulation settings every family's
configuration extends, with its fields' units), the checks of its fields and the overrides
(``--set KEY=VALUE``). The result of a run is :mod:`ppp_pin.experiments.result`'s."""

from __future__ import annotations

import contextlib
import dataclasses
import functools
import itertools
import json
import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, ClassVar

import numpy as np

from ppp_pin.control.gains import gain_matrix
from ppp_pin.errors import ExperimentError, InvalidArgumentError
from ppp_pin.jsonable import jsonable
from ppp_pin.robot import Robot
from ppp_pin.sim import SimulationSettings
from ppp_pin.sim.environment import ElasticPlane

if TYPE_CHECKING:
    from ppp_pin.sim.result import Run
    from ppp_pin.theory.loop import ClosedLoop

__all__ = [
    "ACCELERATION_GAINS", "JOINT_DAMPING", "JOINT_EFFORT", "JOINT_POSITION", "JOINT_STIFFNESS",
    "SINE_UNITS", "TASK_SPLINE_UNITS", "VELOCITY_UNITS", "ExperimentSpec", "RunConfig",
    "apply_overrides", "check_choice", "check_gains", "check_matrix", "check_plane",
    "check_scalar", "check_start", "check_times", "check_vector", "check_waypoints",
    "elastic_plane", "final_set_point", "is_derived", "robot_of",
    "start_of", "x_0_follows_start",
]  # fmt: skip

@dataclass(frozen=True)
class ExperimentSpec:
    """An experiment of the registry: its name, report section and figures, a one-line title
    and the factory of its default configuration (whose family runs it, :meth:`RunConfig.run`).

    Attributes:
        name: the experiment's name (``ppp-pin run NAME``).
        section: the report section it reproduces.
        figures: the report's figure numbers it reproduces.
        title: one line for lists and the report page.
        configure: ``configure(**fields) -> RunConfig``: the default configuration (the
            report's values), with fields replaced by keyword.
        runner: ``runner(spec, config) -> ExperimentResult`` for a user's own experiment;
            None (the catalogue's): the configuration's family runs it,
            :meth:`RunConfig.run`.
        claims: the report's claims its run makes, by kind (:data:`ppp_pin.checks.CLAIMS`:
            ``"rest"``, ``"tracking"``, ...), each checked on every robot it runs on.
    """

    name: str
    section: int
    figures: tuple[int, ...]
    title: str
    configure: Callable[..., RunConfig]
    runner: Callable[[ExperimentSpec, RunConfig], Run] | None = None
    claims: tuple[str, ...] = ()

    def config(self) -> RunConfig:
        """The default configuration (built once: a configuration is immutable)."""
        return self._default

    @functools.cached_property
    def _default(self) -> RunConfig:
        return self.configure()

    def run(self, config: RunConfig, robot: Robot | None = None) -> Run:
        """Run the experiment with ``config`` (of the type its :meth:`config` gives), on
        ``robot`` if given (a derived configuration names its robot otherwise)."""
        expected = type(self.config())
        if not isinstance(config, expected):
            raise ExperimentError(
                f"experiment {self.name!r} got a {type(config).__name__}; expected a "
                f"{expected.__name__} (experiments.config({self.name!r}, ...) makes one)"
            )
        if self.runner is not None:
            if robot is None:
                return self.runner(self, config)
            return self.runner(self, config, robot)  # type: ignore[call-arg]
        return config.run(self, robot)


#: A joint quantity's unit in a family's ``UNITS``: resolved per joint from the robot's joint
#: types (m or rad, N or N m, ...) by :func:`ppp_pin.robot.joint_quantity_units`.
JOINT_POSITION, JOINT_EFFORT, JOINT_STIFFNESS, JOINT_DAMPING = (
    "joint position", "joint effort", "joint stiffness", "joint damping"
)

#: Units and meanings several families declare alike (their ``UNITS``).
SINE_UNITS = {
    "amplitude": (
        JOINT_POSITION, "amplitude A of the reference q_d = A sin(ω t), per joint ({joints})"
    ),
    "omega": ("rad/s", "angular frequency ω of the sinusoidal reference"),
    "offset": (
        JOINT_POSITION, "mean of the reference q_d = offset + A sin(ω t) ({joints}); null: 0"
    ),
}
VELOCITY_UNITS = {
    "velocities": (
        "-",
        'spline velocities at the via points: "continuous" (continuous accelerations) or '
        '"heuristic" (zero where the slope changes sign)',
    ),
}
TASK_SPLINE_UNITS = {
    "times": ("s", "instants of the waypoints, strictly increasing"),
    "x_waypoints": ("m", "waypoints of x_d,x at `times`"),
    "y_waypoints": ("m", "waypoints of x_d,y at `times`"),
    "z_waypoints": ("m", "waypoints of x_d,z at `times`"),
    **VELOCITY_UNITS,
}
#: An inverse-dynamics law's gains: K_P, K_D act on accelerations (times the model's inertia).
ACCELERATION_GAINS = {
    "Kp": ("1/s²", "proportional gain K_P (the law multiplies it by the model's inertia)"),
    "Kd": ("1/s", "derivative gain K_D (the law multiplies it by the model's inertia)"),
}

#: The metadata of the fields a set-up derived for another robot sets (unset on the report's).
_DERIVED = {"derived": True}


@dataclass(frozen=True)
class RunConfig(SimulationSettings):
    """The simulation settings (:class:`~ppp_pin.sim.SimulationSettings`, validated there) with
    the experiments' defaults; every experiment's configuration extends it with its own fields.

    Attributes:
        duration: simulated time [s] (default 5).
        dt: fixed step [s].
        integrator: ``"euler"`` or ``"rk4"``.
        joint_limits: ``"stop"``, ``"record"`` or ``"error"`` (see :mod:`ppp_pin.sim`).
        torque_limit: saturation [N or N m]; the report saturates at ±50. None saturates
            each joint at its URDF effort limit (the arms of :mod:`ppp_pin.experiments.arms`).
        robot: on a set-up derived for another robot (:mod:`ppp_pin.experiments.derived`)
            the robot as given (a built-in name, a URDF or card path), or its name when a
            loaded :class:`~ppp_pin.robot.Robot` was given; ``""`` on the catalogue's own.
        ee: the end-effector frame (None: the robot's default).
        q_start: the derived start configuration q_s [m or rad], (nv,).
        setup: the numbers of the rule, as written to ``NAME.json``.
    """

    UNITS: ClassVar[dict[str, tuple[str, str]]] = {
        "duration": ("s", "simulated time"),
        "dt": ("s", "fixed step of the simulation and of the digital controller"),
        "integrator": ("-", '"euler" (semi-implicit Euler) or "rk4"'),
        "joint_limits": (
            "-",
            '"stop" (rigid end stops), "record" (run through, record the excursion) or "error"',
        ),
        "torque_limit": (JOINT_EFFORT, "saturation of every joint; null: each joint's URDF effort"),
        "robot": ("-", "the robot the set-up was derived for (a built-in name, URDF or card path)"),
        "ee": ("-", "its end-effector frame (null: the robot's default)"),
        "q_start": (
            JOINT_POSITION,
            "start configuration q_s of the derived set-up, one value per joint ({joints})",
        ),
        "setup": ("-", "the numbers of the derivation rule, as written to NAME.json"),
    }

    duration: float = 5.0
    torque_limit: float | tuple[float, ...] | None = 50.0
    robot: str = field(default="", metadata=_DERIVED)
    ee: str | None = field(default=None, metadata=_DERIVED)
    q_start: tuple[float, ...] = field(default=(), metadata=_DERIVED)
    setup: Mapping[str, Any] = field(default_factory=dict, metadata=_DERIVED)

    #: Joints of the robot the catalogue's set-up is written for (the PPP's 3; None: known
    #: only once the robot is loaded).
    HOME_NV: ClassVar[int | None] = 3

    @property
    def nv(self) -> int | None:
        """The joints of the robot it runs on: on a derived set-up the size of the
        derivation's joint box (an override of ``q_start`` is checked against the robot when
        the run starts, :func:`start_of`), else :attr:`HOME_NV`."""
        if self.robot:
            return len(self.setup.get("box_lower", self.q_start))
        return self.HOME_NV

    def field_help(self) -> dict[str, tuple[str, str]]:
        """Every field's (unit, meaning), as the family declares them (``UNITS`` of each class
        of the configuration's, the most derived winning): what ``ppp-pin show`` prints. A
        joint quantity's unit (:data:`JOINT_POSITION`, ...) is resolved on the robot,
        ``{joints}`` in a meaning reads its joint names."""
        out: dict[str, tuple[str, str]] = {}
        for base in reversed(type(self).__mro__):
            out.update(vars(base).get("UNITS", {}))
        return out

    @property
    def home(self) -> str:
        """The robot the catalogue's set-up is written for (a built-in name): the PPP."""
        return "ppp"

    @property
    def derives(self) -> bool:
        """Whether the family has a rule for its set-up on another robot (:meth:`for_robot`)."""
        return type(self).for_robot is not RunConfig.for_robot

    def for_robot(
        self, robot: Robot, joint: Any, setup: dict[str, Any]
    ) -> tuple[type[RunConfig] | None, dict[str, Any]]:
        """The family's rule for its set-up on ``robot`` (:mod:`ppp_pin.experiments.derived`):
        the configuration class (None: this one's) and its fields, from the joint part of the
        rule ``joint`` (a :class:`~ppp_pin.experiments.derived.Derivation`) and this
        configuration's variant; the rule's own numbers go into ``setup``. The base class has
        none (the experiment runs on its own robot only)."""
        raise ExperimentError(f"{type(self).__name__} runs on its own robot only")

    def run(self, spec: ExperimentSpec, robot: Robot | None = None) -> Run:
        """Run experiment ``spec`` with this configuration, on ``robot`` if given (else the
        robot the configuration names): the family's runner."""
        raise NotImplementedError(f"{type(self).__name__} has no runner")

    def loop(self, plant: Robot | None = None) -> ClosedLoop:
        """The closed loop the analysis linearises (:class:`ppp_pin.analysis.ClosedLoop`), built
        as the family's runner builds its run (robot, law, start, environment), on ``plant``
        for a derived set-up (None: the robot the configuration names). The base class has
        none."""
        raise InvalidArgumentError(f"no analysis for {type(self).__name__}")

    @property
    def analysed(self) -> bool:
        """Whether the family has a closed-loop model for the analysis (:meth:`loop`)."""
        return type(self).loop is not RunConfig.loop

    def to_dict(self) -> dict[str, Any]:
        """The fields as written to ``NAME.json`` (``"config"``): every field, but those of a
        derived set-up (``robot``, ``ee``, ``q_start``, ``setup``) on the catalogue's own."""
        values = dataclasses.asdict(self)
        if not self.robot:
            for f in dataclasses.fields(self):
                if f.metadata.get("derived"):
                    del values[f.name]
        return values

    def sim_kwargs(self) -> dict[str, Any]:
        """The five settings as keyword arguments of :func:`ppp_pin.sim.simulate`."""
        return dataclasses.asdict(self.simulation_settings())

    def refused_overrides(self) -> dict[str, str]:
        """The fields an override may not set on this configuration, each with why and what
        to set instead (:func:`apply_overrides` refuses them): a field the run does not use
        here, or one derived from others. On a derived set-up the robot, its frame and the
        derivation's record (what the set-up was derived from); on the report's set-up the
        fields of a derived one."""
        if not self.robot:
            return dict.fromkeys(
                ("robot", "ee", "q_start", "setup"),
                "a field of a set-up derived for another robot: choose the robot with "
                "--robot ROBOT (experiments.run(name, robot=...)), its frame with --ee FRAME",
            )
        return {
            "robot": "the robot is chosen with --robot ROBOT (experiments.run(name, robot=...))",
            "ee": "the end-effector frame is chosen with --ee FRAME "
            "(experiments.run(name, ee=...))",
            "setup": (
                "it is the record of the derivation, written to NAME.json; set the fields it "
                "derived instead (q_start, the set points, the gains, ...)"
            ),
        }

    def settable(self) -> dict[str, Any]:
        """The fields an override may name, with their values (their types read an override
        given as text): every field here."""
        return {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}


def x_0_follows_start(config: RunConfig) -> dict[str, str]:
    """The refusal of ``x_0`` on a derived set-up of a position-task family: it starts at
    q_start, and x_0 = FK(q_start) follows it (empty on the catalogue's set-up)."""
    if not config.robot:
        return {}
    return {
        "x_0": "a derived set-up starts at q_start and x_0 = FK(q_start) follows it: set q_start"
    }


def is_derived(config: RunConfig) -> bool:
    """Whether ``config`` is a set-up derived for another robot (its ``robot`` is set)."""
    return bool(config.robot)


def robot_of(config: RunConfig, robot: Robot | None = None) -> Robot:
    """The robot a run is on: ``robot`` if given, else the derived configuration's
    ``robot`` (resolved by :func:`ppp_pin.robots.resolve_robot`), else the packaged PPP."""
    if robot is not None:
        return robot
    if config.robot:
        from ppp_pin.robot.catalog import resolve_robot

        return resolve_robot(config.robot, ee=config.ee)
    from ppp_pin.robot import load_robot

    return load_robot()


def start_of(config: RunConfig, robot: Robot) -> np.ndarray:
    """The start q: a derived configuration's ``q_start``, else 0 (the report's start)."""
    if config.robot:
        return check_start("q_start", config.q_start, robot)
    return np.zeros(robot.nq)


def check_start(name: str, value: Any, robot: Robot) -> np.ndarray:
    """A start configuration ``name`` checked: nv finite numbers inside the robot's joint box
    (the error names the joints, their values and ranges)."""
    try:
        q = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        q = np.zeros(0)
    if q.shape != (robot.nv,) or not np.all(np.isfinite(q)):
        raise ExperimentError(
            f"{name} must be {robot.nv} finite numbers (one per joint of {robot.name!r}: "
            f"{', '.join(robot.joint_names)}), got {value!r}"
        )
    outside = (q < robot.q_lower) | (q > robot.q_upper)
    if outside.any():
        joints = [
            f"{joint} = {angle:g} not in [{low:g}, {high:g}]"
            for joint, angle, low, high, out in zip(
                robot.joint_names, q, robot.q_lower, robot.q_upper, outside
            )
            if out
        ]
        raise ExperimentError(f"{name} lies outside the joint limits: {'; '.join(joints)}")
    return q


# --- validation of configuration fields (used by every experiment's __post_init__) -------------


def _example(config: RunConfig, name: str) -> str:
    """`` (e.g. the default ...)`` for a field whose class default is a value, else ``""`` (and
    for a derived set-up, whose class defaults are the report's or an arm's)."""
    if config.robot:  # the class default is another robot's number
        return ""
    default = next(f.default for f in dataclasses.fields(config) if f.name == name)
    if default is None or default is dataclasses.MISSING or default == ():
        return ""
    return f" (e.g. the default {jsonable(default)!r})"


def _numbers(value: Any) -> tuple[float, ...] | None:
    """``value`` as floats when it is a flat sequence of real numbers (no bools), else None."""
    if isinstance(value, np.ndarray):
        value = value.tolist()
    if not isinstance(value, (list, tuple)):
        return None
    if not all(
        isinstance(v, (int, float, np.integer, np.floating)) and not isinstance(v, (bool, np.bool_))
        for v in value
    ):
        return None
    return tuple(float(v) for v in value)


def check_vector(config: RunConfig, name: str, size: int, optional: bool = False) -> None:
    """Field ``name`` must be ``size`` finite numbers (None too if ``optional``); stored as floats.

    Raises:
        ValueError: naming the field, what was given and what is valid.
    """
    value = getattr(config, name)
    if value is None and optional:
        return
    numbers = _numbers(value)
    if numbers is None or len(numbers) != size:
        also = " or null" if optional else ""
        raise ValueError(
            f"{name} must be a list of {size} numbers{also}{_example(config, name)}, got {value!r}"
        )
    if not all(math.isfinite(v) for v in numbers):
        raise ValueError(f"{name} must be {size} finite numbers, got {list(numbers)}")
    object.__setattr__(config, name, numbers)


def check_matrix(config: RunConfig, name: str, rows: int, columns: int) -> None:
    """Field ``name`` must be ``rows`` lists of ``columns`` finite numbers; stored as tuples."""
    value = getattr(config, name)
    if isinstance(value, np.ndarray):
        value = value.tolist()
    numbers = [_numbers(row) for row in value] if isinstance(value, (list, tuple)) else [None]
    if len(numbers) != rows or any(row is None or len(row) != columns for row in numbers):
        raise ValueError(
            f"{name} must be {rows} list(s) of {columns} numbers{_example(config, name)}, "
            f"got {value!r}"
        )
    if not all(math.isfinite(v) for row in numbers for v in row):  # type: ignore[union-attr]
        raise ValueError(f"{name} must be finite, got {value!r}")
    object.__setattr__(config, name, tuple(numbers))


def check_times(config: RunConfig, name: str = "times") -> None:
    """Field ``name`` must be at least two finite, strictly increasing instants [s]."""
    value = getattr(config, name)
    numbers = _numbers(value)
    if numbers is None or len(numbers) < 2:
        raise ValueError(
            f"{name} must be a list of at least 2 instants [s]{_example(config, name)}, "
            f"got {value!r}"
        )
    check_vector(config, name, len(numbers))
    if any(b <= a for a, b in itertools.pairwise(numbers)):
        raise ValueError(f"{name} must be strictly increasing [s], got {list(numbers)}")


def check_waypoints(config: RunConfig, *names: str) -> None:
    """``times`` strictly increasing [s] and each field of ``names`` one number per time."""
    check_times(config)
    times = list(config.times)  # type: ignore[attr-defined]
    for name in names:
        try:
            check_vector(config, name, len(times))
        except ValueError as exc:
            raise ValueError(f"{exc}; one waypoint per time, times = {times}") from exc


def check_scalar(
    config: RunConfig,
    name: str,
    minimum: float | None = None,
    strict: bool = False,
    maximum: float | None = None,
) -> None:
    """Field ``name`` must be a finite number, > ``minimum`` (``strict``) or >= it, <= ``maximum``.

    Raises:
        ValueError: naming the field, what was given and the valid range.
    """
    value = getattr(config, name)
    bounds = []
    if minimum is not None:
        bounds.append(f"{'>' if strict else '>='} {minimum:g}")
    if maximum is not None:
        bounds.append(f"<= {maximum:g}")
    valid = "a finite number" + (" " + " and ".join(bounds) if bounds else "")
    if (
        isinstance(value, (bool, np.bool_))
        or not isinstance(value, (int, float, np.integer, np.floating))
        or not math.isfinite(value)
        or (minimum is not None and (value <= minimum if strict else value < minimum))
        or (maximum is not None and value > maximum)
    ):
        raise ValueError(f"{name} must be {valid}, got {value!r}")


def check_choice(config: RunConfig, name: str, choices: Sequence[Any]) -> None:
    """Field ``name`` must be one of ``choices``."""
    value = getattr(config, name)
    if not any(type(value) is type(choice) and value == choice for choice in choices):
        raise ValueError(f"{name} must be one of {tuple(choices)}, got {value!r}")


def check_gains(config: RunConfig, *names: str, size: int, positive: Sequence[str] = ()) -> None:
    """Validate gain fields as the laws will: :func:`~ppp_pin.control.gains.gain_matrix`.

    Args:
        names: the gain fields, each a scalar, a ``size``-vector (diagonal) or a matrix.
        size: the laws' dimension (nv for joint laws, the task dimension for operational ones).
        positive: the names that must be positive definite (masses M_d, M_t; Λ).

    Raises:
        GainError: (a ValueError) wrong shape, non-finite, non-symmetric or negative (or, in
            ``positive``, not positive definite), so a bad override is refused before anything
            runs.
    """
    for name in names:
        gain_matrix(name, getattr(config, name), size, positive=name in positive)


def check_plane(config: RunConfig) -> None:
    """The contact plane's fields: ``stiffness`` K > 0 [N/m], ``normal`` n (non-zero, 3), and
    ``rest_position`` x_r [m] (3), as :class:`~ppp_pin.environment.ElasticPlane` takes them."""
    check_scalar(config, "stiffness", minimum=0.0, strict=True)
    check_vector(config, "normal", 3)
    check_vector(config, "rest_position", 3)
    if not any(config.normal):  # type: ignore[attr-defined]
        raise ValueError(
            "normal must be a non-zero 3-vector (the contact normal, pointing into the "
            f"environment){_example(config, 'normal')}, got {list(config.normal)}"  # type: ignore[attr-defined]
        )


def elastic_plane(config: RunConfig) -> ElasticPlane:
    """The contact plane of a configuration with the fields :func:`check_plane` checks."""
    return ElasticPlane(
        stiffness=config.stiffness,  # type: ignore[attr-defined]
        normal=config.normal,  # type: ignore[attr-defined]
        rest_position=config.rest_position,  # type: ignore[attr-defined]
    )


def final_set_point(reference: Any, duration: float) -> tuple[np.ndarray, str | None]:
    """Where a reference ends (the set point the analysis linearises at) and, for a moving
    one, a note saying so: a constant's value; a spline's last way point; else the value at
    ``duration`` [s]."""
    from ppp_pin.trajectory import Constant, CubicSpline

    if isinstance(reference, Constant):
        return np.atleast_1d(np.asarray(reference.value, float)), None
    positions = np.asarray(reference.sample(np.linspace(0.0, duration, 101))[0], float)
    if np.all(positions == positions[:1]):  # e.g. a spline through equal waypoints
        return positions[0], None
    if isinstance(reference, CubicSpline):
        end = float(np.asarray(reference.times)[-1])
        value = np.asarray(reference(end)[0], float)
        return value, (
            f"time-varying reference (a spline until t = {end:g} s): the loop is analysed at "
            "its final set point; along the reference the error dynamics hold"
        )
    value = np.asarray(reference(duration)[0], float)
    return value, (
        "time-varying reference (not constant to the end): the loop is analysed at the "
        f"reference's value at t = {duration:g} s with zero rates; the error dynamics hold along it"
    )


def _coerce(value: Any, default: Any) -> Any:
    """Coerce an override (maybe a string from the command line) to the default's type."""
    if isinstance(value, str) and not isinstance(default, str):
        if value.strip().lower() in ("inf", "+inf", "infinity"):  # e.g. torque_limit=inf
            return float("inf")
        with contextlib.suppress(json.JSONDecodeError):
            value = json.loads(value)
    if isinstance(default, bool):
        if isinstance(value, bool):
            return value
        raise ValueError(f"expected true or false, got {value!r}")
    if isinstance(default, float) and isinstance(value, int) and not isinstance(value, bool):
        return float(value)
    if isinstance(default, tuple):
        if isinstance(value, str) and "," in value:  # "0.1,0.2,0.3" as well as [0.1, 0.2, 0.3]
            integers = bool(default) and all(
                isinstance(v, int) and not isinstance(v, bool) for v in default
            )
            with contextlib.suppress(ValueError):
                value = [(int if integers else float)(part) for part in value.split(",")]
        if isinstance(value, (list, tuple, np.ndarray)):
            return tuple(
                tuple(row) if isinstance(row, (list, np.ndarray)) else row for row in value
            )
        return value
    return value


def apply_overrides(
    config: RunConfig,
    overrides: Mapping[str, Any],
    name: str,
    factory: Callable[..., RunConfig] | None = None,
) -> RunConfig:
    """``config`` with ``overrides`` replacing its fields; bad keys or values raise.

    With ``factory`` (the experiment's ``configure``) the configuration is built anew from the
    overrides, so that defaults which depend on other fields (an arm's start ``q0``) follow
    them; ``config`` then only gives the fields' types.
    """
    valid = config.settable()
    refusals = config.refused_overrides()
    unknown = sorted(set(overrides) - set(valid))
    if unknown:
        settable = sorted(set(valid) - set(refusals))
        raise ExperimentError(
            f"unknown override(s) {unknown} for experiment {name!r}; valid: {settable}"
        )
    refused = sorted(set(overrides) & set(refusals))
    if refused:
        raise ExperimentError(
            "; ".join(f"{key} cannot be set for {name!r}: {refusals[key]}" for key in refused)
        )
    changes = {}
    for key, value in overrides.items():
        try:
            changes[key] = _coerce(value, valid[key])
        except ValueError as exc:
            raise ExperimentError(f"override {key}={value!r} for {name!r}: {exc}") from exc
    try:
        if factory is not None:
            return factory(**changes)
        return dataclasses.replace(config, **changes)
    except (ValueError, TypeError) as exc:
        raise ExperimentError(f"invalid override for {name!r}: {exc}") from exc
