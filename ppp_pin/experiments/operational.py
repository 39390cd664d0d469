"""Report sections 9-10: operational-space PD with gravity compensation and inverse dynamics.

Both start, as the report does, from the end-effector position x_0 = (0.2, 0.2, 0.2502) m
(q = 0) and saturate the torques at ±50 N. The PPP maps x = d1 + 0.2, y = d3 + 0.2,
z = d2 + 0.2502, so its joint limits make the workspace the box [0, 0.4]³ m: every set point
and waypoint of these two sections lies inside it (checked at run time, see
:func:`limit_notes`).

Gravity acts on z only (g_A = (0, 0, 47.8728) N): of the ±50 N of joint d2, only 2.13 N are
left to accelerate the end effector upwards, (50 − 47.87) / 4.88 = 0.44 m/s². The references
are chosen so that no motion needs more.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from functools import partial
from typing import TYPE_CHECKING, Any, ClassVar

import numpy as np

from ppp_pin import kinematics
from ppp_pin.control.operational import OperationalInverseDynamics, OperationalPD, TaskTracking
from ppp_pin.errors import ReachabilityError
from ppp_pin.experiments import derived, derived_task
from ppp_pin.experiments.arms import ArmPDConfig, ArmPoseConfig
from ppp_pin.experiments.common import family_result
from ppp_pin.experiments.configuration import (
    ACCELERATION_GAINS,
    TASK_SPLINE_UNITS,
    ExperimentSpec,
    RunConfig,
    check_choice,
    check_gains,
    check_vector,
    check_waypoints,
    final_set_point,
    is_derived,
    robot_of,
    start_of,
    x_0_follows_start,
)
from ppp_pin.experiments.result import ExperimentResult, saturation_notes
from ppp_pin.robot import Robot
from ppp_pin.rotations import wrap_angles
from ppp_pin.sim import SimulationResult, simulate
from ppp_pin.trajectory import VELOCITY_RULES, Constant, CubicSpline

if TYPE_CHECKING:
    from ppp_pin.theory.loop import ClosedLoop

__all__ = [
    "EXPERIMENTS",
    "OperationalInverseDynamicsConfig",
    "OperationalPDConfig",
    "limit_notes",
    "per_axis_reference",
    "saturation_notes",
    "start_configuration",
    "tracking_metrics",
]

REPORT_START = (0.2, 0.2, 0.2502)
#: Dimension of the position task x = (x, y, z): every vector field and gain here has 3.
TASK = 3


@dataclass(frozen=True)
class OperationalPDConfig(RunConfig):
    """§9: from x_0 = (0.2, 0.2, 0.2502) m to the set point x_d = (0.3, 0.3, 0.3) m.

    Gains: K_P = 400 N/m and K_D = 100 N s/m on every axis. With gravity compensated each
    axis is b_i ẍ + K_D ẋ + K_P x = K_P x_d with B_A = diag(7.76, 2.0, 4.88) kg: ω_n =
    √(K_P/b_i) = 7.2, 14.1, 9.1 rad/s and ζ = K_D / (2 √(K_P b_i)) = 0.90, 1.77, 1.13, so
    x and y settle within about 1 s. At t = 0 the law asks K_P x̃ = 40 N on x and y, and on z
    19.9 N + g = 67.8 N: joint d2 saturates at 50 N and z rises at first at 0.44 m/s² only
    (recorded in the result); still settled within 3 s.

    Without compensation the equilibrium is K_P x̃ = g_A: z settles g_A,z / K_P,z =
    47.8728 / 400 = 0.120 m below x_d,z, at 0.180 m (inside the box; report §9's "fall").
    """

    UNITS: ClassVar[dict[str, tuple[str, str]]] = {
        "x_0": ("m", "initial end-effector position"),
        "x_d": ("m", "desired end-effector position"),
        "Kp": ("N/m", "proportional gain K_P"),
        "Kd": ("N s/m", "derivative gain K_D"),
        "gravity_compensation": ("-", "true: the law adds g(q)"),
    }

    duration: float = 3.0
    x_0: tuple[float, ...] = REPORT_START
    x_d: tuple[float, ...] = (0.3, 0.3, 0.3)
    Kp: float = 400.0
    Kd: float = 100.0
    gravity_compensation: bool = True

    def __post_init__(self) -> None:
        super().__post_init__()
        check_vector(self, "x_0", TASK)
        check_vector(self, "x_d", TASK)
        check_gains(self, "Kp", "Kd", size=TASK)
        check_choice(self, "gravity_compensation", (True, False))

    def refused_overrides(self) -> dict[str, str]:
        """A derived set-up starts at q_start and x_0 = FK(q_start) follows it
        (:func:`~ppp_pin.experiments.derived.follow_start`): x_0 is not set there."""
        return {**super().refused_overrides(), **x_0_follows_start(self)}

    def law(self, robot: Robot) -> OperationalPD:
        """§9's PD on ``robot``'s end-effector position."""
        return OperationalPD(
            model=robot, Kp=self.Kp, Kd=self.Kd, gravity_compensation=self.gravity_compensation
        )

    def for_robot(
        self, robot: Robot, joint: derived.Derivation, setup: dict[str, Any]
    ) -> tuple[type[RunConfig] | None, dict[str, Any]]:
        """§9 on another robot (:mod:`ppp_pin.experiments.derived`): from x_0 = FK(q_s) to
        x_d = FK(q_d), the task gains (stiffened without gravity compensation), ten time
        constants; on an arm the pose task (:class:`~ppp_pin.experiments.arms.ArmPDConfig`)."""
        plain = not self.gravity_compensation

        def position(task: derived_task.TaskDerivation) -> dict[str, Any]:
            return {
                "x_0": derived.vector(task.x_0),
                "x_d": derived.vector(task.x_d),
                "Kp": task.Kp_no_gravity if plain else task.Kp,
                "Kd": task.Kd_no_gravity if plain else task.Kd,
                "duration": task.settle,
                "gravity_compensation": self.gravity_compensation,
            }

        def pose(pose: derived_task.PoseDerivation) -> dict[str, Any]:
            c = pose.stiffening if plain else 1.0
            gains = {"Kp": derived.vector(pose.Kp), "Kd": derived.vector(pose.Kd)}
            if plain:  # stiffened by c (module docstring of derived)
                gains = {
                    "Kp": derived.vector(c * pose.Kp),
                    "Kd": derived.vector(math.sqrt(c) * pose.Kd),
                }
            return {
                **derived_task.posture_fields(pose, c),
                **gains,
                "x_d": derived.vector(wrap_angles(pose.x_d)),
                "duration": 20.0 / derived_task.ARM_OMEGA,
                "gravity_compensation": self.gravity_compensation,
            }

        return derived_task.task_family(robot, joint, setup, position, ArmPDConfig, pose)

    def run(self, spec: ExperimentSpec, robot: Robot | None = None) -> ExperimentResult:
        return _pd(robot_of(self, robot), spec, self)

    def loop(self, plant: Robot | None = None) -> ClosedLoop:
        """The run's closed loop for the analysis (:meth:`RunConfig.loop`): the PD at x_d."""
        from ppp_pin.theory.loop import ClosedLoop

        robot = robot_of(self, plant)
        q0 = start_configuration(robot, self.x_0, self)
        return ClosedLoop(robot, self.law(robot), np.asarray(self.x_d, float), q0)

@dataclass(frozen=True)
class OperationalInverseDynamicsConfig(RunConfig):
    """§10: cubic splines per axis through the report's waypoints at ``times``.

    Waypoints x = (0.2, 0.25, 0.3), y = (0.2, 0.1, 0.2), z = (0.2502, 0.2, 0.1) m, zero
    velocity at both ends, accelerations continuous at the via point; the times (0, 1.5, 3) s
    (the report gives none) keep the deceleration of the descending z, an upward acceleration,
    at 0.17 m/s², well inside the 0.44 m/s² the saturated d2 allows over gravity.

    Gains: K_P = 400 1/s², K_D = 40 1/s: the error ẍ̃ + K_D ẋ̃ + K_P x̃ = 0 is critically
    damped with ω_n = 20 rad/s. The run starts on the reference, so only the sampling of the
    digital controller leaves an error.
    """

    UNITS: ClassVar[dict[str, tuple[str, str]]] = {
        **TASK_SPLINE_UNITS,
        **ACCELERATION_GAINS,
    }

    duration: float = 4.0
    times: tuple[float, ...] = (0.0, 1.5, 3.0)
    x_waypoints: tuple[float, ...] = (0.2, 0.25, 0.3)
    y_waypoints: tuple[float, ...] = (0.2, 0.1, 0.2)
    z_waypoints: tuple[float, ...] = (0.2502, 0.2, 0.1)
    velocities: str = "continuous"
    Kp: float = 400.0
    Kd: float = 40.0

    def __post_init__(self) -> None:
        super().__post_init__()
        check_waypoints(self, "x_waypoints", "y_waypoints", "z_waypoints")
        check_choice(self, "velocities", VELOCITY_RULES)
        check_gains(self, "Kp", "Kd", size=TASK)

    def law(self, robot: Robot) -> OperationalInverseDynamics:
        """§10's law on ``robot``'s end-effector position."""
        return OperationalInverseDynamics(model=robot, Kp=self.Kp, Kd=self.Kd)

    def reference(self) -> CubicSpline:
        """x_d(t): the per-axis cubic splines through the waypoints at ``times``."""
        return per_axis_reference(self)

    def for_robot(
        self, robot: Robot, joint: derived.Derivation, setup: dict[str, Any]
    ) -> tuple[type[RunConfig] | None, dict[str, Any]]:
        """§10 on another robot (:mod:`ppp_pin.experiments.derived`): splines through x_0,
        FK(q_s + Δ/2), x_d, K_P = ω², K_D = 2 ζ ω; on an arm the pose task at 2 ω_arm
        (:class:`~ppp_pin.experiments.arms.ArmPoseConfig`)."""

        def position(task: derived_task.TaskDerivation) -> dict[str, Any]:
            return {
                **derived_task.task_spline(task),
                "Kp": derived.OMEGA**2,
                "Kd": 2 * derived.ZETA * derived.OMEGA,
            }

        def pose(pose: derived_task.PoseDerivation) -> dict[str, Any]:
            omega = 2 * derived_task.ARM_OMEGA
            return {
                **derived_task.posture_fields(pose),
                **derived_task.pose_spline(pose),
                "Kp": omega**2,
                "Kd": 2 * derived.ZETA * omega,
                "duration": 2.5,
            }

        return derived_task.task_family(robot, joint, setup, position, ArmPoseConfig, pose)

    def run(self, spec: ExperimentSpec, robot: Robot | None = None) -> ExperimentResult:
        return _inverse_dynamics(robot_of(self, robot), spec, self)

    def loop(self, plant: Robot | None = None) -> ClosedLoop:
        """The run's closed loop for the analysis (:meth:`RunConfig.loop`): at the spline's end."""
        from ppp_pin.theory.loop import ClosedLoop

        robot = robot_of(self, plant)
        reference = self.reference()
        x_d, moving = final_set_point(reference, self.duration)
        q0 = start_configuration(robot, reference(0.0)[0], self)
        return ClosedLoop(robot, self.law(robot), x_d, q0, time_varying=moving)

# --- shared by the operational and interaction experiments ---------------------------------


def per_axis_reference(config: Any) -> CubicSpline:
    """x_d(t) of a configuration with per-axis way points (``times``, ``x_waypoints``,
    ``y_waypoints``, ``z_waypoints`` [s, m]) and a ``velocities`` rule: one cubic spline per
    axis (§10, §12-13)."""
    return CubicSpline.per_axis(
        config.times,
        config.x_waypoints,
        config.y_waypoints,
        config.z_waypoints,
        velocities=config.velocities,
    )


def start_configuration(robot: Robot, x_0: Any, config: RunConfig | None = None) -> np.ndarray:
    """q at which the end effector is at x_0 [m] (raises if outside the joint limits); a
    derived ``config``'s own ``q_start`` (whose FK is x_0) where one is given."""
    if config is not None and is_derived(config):
        return start_of(config, robot)
    return kinematics.inverse(robot, np.asarray(x_0, dtype=float))


def limit_notes(robot: Robot, points: Mapping[str, Any]) -> list[str]:
    """A note for each labelled end-effector position [m] that lies beyond the joint limits."""
    notes = []
    for label, point in points.items():
        try:
            kinematics.inverse(robot, np.asarray(point, dtype=float))
        except ReachabilityError as exc:
            notes.append(f"{label} {np.round(np.asarray(point), 6).tolist()} m: {exc}")
    return notes


def tracking_metrics(sim: SimulationResult) -> dict[str, Any]:
    """Final error, RMS and max tracking error of x_e against the logged x_d, per axis [m]."""
    error = sim.signals["x_d"] - sim.x
    return {
        "final_error": error[-1],
        "final_error_norm": float(np.linalg.norm(error[-1])),
        "rms_tracking_error": np.sqrt(np.mean(error**2, axis=0)),
        "max_abs_tracking_error": np.max(np.abs(error), axis=0),
    }


def _pd(robot: Robot, spec: ExperimentSpec, config: OperationalPDConfig) -> ExperimentResult:
    law = config.law(robot)
    controller = TaskTracking(law=law, reference=Constant(config.x_d))
    q0 = start_configuration(robot, config.x_0, config)
    sim = simulate(robot, controller, q0, settings=config)
    metrics = tracking_metrics(sim)
    notes = limit_notes(robot, {"set point x_d": config.x_d})
    if not config.gravity_compensation:
        notes.append(
            "no gravity compensation: the equilibrium is Kp (x_d - x_e) = g_A, so z settles "
            "g_A,z / Kp,z below x_d,z"
        )
    notes = (*notes, *saturation_notes(sim))
    return family_result(spec, config, robot, sim, law.gains(), metrics, notes)


def _inverse_dynamics(
    robot: Robot, spec: ExperimentSpec, config: OperationalInverseDynamicsConfig
) -> ExperimentResult:
    law = config.law(robot)
    reference = config.reference()
    controller = TaskTracking(law=law, reference=reference)
    q0 = start_configuration(robot, reference(0.0)[0], config)
    sim = simulate(robot, controller, q0, settings=config)
    waypoints = np.column_stack([config.x_waypoints, config.y_waypoints, config.z_waypoints])
    notes = limit_notes(robot, {f"waypoint {k}": point for k, point in enumerate(waypoints)})
    notes = (*notes, *saturation_notes(sim))
    return family_result(spec, config, robot, sim, law.gains(), tracking_metrics(sim), notes)


EXPERIMENTS = (
    ExperimentSpec(
        "operational_pd_gravity", 9, (), "Operational-space PD with gravity compensation",
        OperationalPDConfig, claims=("task_rest",),
    ),
    ExperimentSpec(
        "operational_pd_no_gravity", 9, (), "Operational-space PD without gravity compensation",
        partial(OperationalPDConfig, gravity_compensation=False),
        claims=("task_rest",),
    ),
    ExperimentSpec(
        "operational_inverse_dynamics", 10, (),
        "Operational-space inverse dynamics, cubic-spline reference",
        OperationalInverseDynamicsConfig, claims=("tracking",),
    ),
)
