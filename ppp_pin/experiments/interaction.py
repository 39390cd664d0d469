"""Report sections 11-15: compliance, impedance, admittance, force and parallel control.

Every run starts, as the report's, at x_0 = (0.2, 0.2, 0.2502) m (q = 0), saturates the
torques at ±50 N, and meets an elastic plane whose normal is the y axis (the PPP's contact
direction, joint d3): h_e = K (y_e − y_r) e_y while y_e > y_r (:mod:`ppp_pin.environment`).

Environment stiffness K = 1000 N/m in every experiment (the report gives none). Reasons:
it is of the order of the robot's own stiffnesses (K_P = 500 N/m here), so the contact
equilibria x_e = (K_P x_d + K x_r)/(K_P + K) fall visibly between x_r and x_d instead of
collapsing on either; the contact mode of the lightest axis, √(K / m3) = √(1000 / 2) =
22 rad/s, is resolved by a 1 ms step many times over; and f_d = 1 N gives a 1 mm
penetration (§14, §15). Override ``stiffness`` to try other surfaces.

Joint limits (the workspace is the box [0, 0.4]³ m, x = d1 + 0.2, y = d3 + 0.2, z = d2 + 0.2502):
each run checks its set points, waypoints and the theoretical contact equilibrium against
them and writes what lies outside into the result's notes. Only §11 is affected: the
report's x_d,y = 0.5 m needs d3 = 0.3 m > 0.2 m, and the contact equilibrium
y_e = (500·0.5 + 1000·0.4)/1500 = 0.433 m needs d3 = 0.233 m. The §11 experiments therefore
run with ``joint_limits="record"`` by default — the report's Simulink model had no end
stops, so this reproduces its figures 18-19 — and the excursion is recorded in
``limit_events`` and the notes. Two limits-respecting variants, by overrides:
``joint_limits="stop"`` (the end stop at y = 0.4 m then carries the load: the end effector
rests on the undeformed plane of ``compliance_contact``, no force), or the set-up moved
inside the box, e.g. ``x_d=(0.3, 0.35, 0.3)`` with ``rest_position=(0.3, 0.3, 0.3)``.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from functools import partial
from typing import TYPE_CHECKING, Any, ClassVar

import numpy as np

from ppp_pin import settling
from ppp_pin.control.interaction import (
    Admittance,
    AdmittanceController,
    Compliance,
    Impedance,
)
from ppp_pin.control.operational import TaskTracking
from ppp_pin.experiments import derived, derived_task
from ppp_pin.experiments.arms import (
    ArmAdmittanceConfig,
    ArmComplianceConfig,
    ArmImpedanceConfig,
)
from ppp_pin.experiments.common import family_result
from ppp_pin.experiments.configuration import (
    TASK_SPLINE_UNITS,
    ExperimentSpec,
    RunConfig,
    check_choice,
    check_gains,
    check_vector,
    check_waypoints,
    robot_of,
)
from ppp_pin.experiments.operational import (
    TASK,
    per_axis_reference,
    start_configuration,
    tracking_metrics,
)
from ppp_pin.experiments.result import ExperimentResult
from ppp_pin.robot import Robot
from ppp_pin.rotations import wrap_angles
from ppp_pin.sim import simulate
from ppp_pin.sim.environment import spring_balance
from ppp_pin.trajectory import VELOCITY_RULES, Constant, Trajectory

if TYPE_CHECKING:
    from ppp_pin.theory.loop import ClosedLoop

from ppp_pin.experiments.contact import (
    WAYPOINT_TIMES,
    ContactConfig,
    contact_metrics,
    contact_notes,
    pose_gains,
    task_plane,
)
from ppp_pin.experiments.force import ForceControlConfig, ParallelForcePositionConfig

__all__ = [
    "EXPERIMENTS",
    "AdmittanceConfig",
    "ComplianceConfig",
    "ContactConfig",
    "ForceControlConfig",
    "ImpedanceConfig",
    "ParallelForcePositionConfig",
]

@dataclass(frozen=True)
class ComplianceConfig(ContactConfig):
    """§11: from x_0 to x_d = (0.3, 0.5, 0.3) m; plane at y_r = 0.51 m (free) or 0.4 m (contact).

    Gains: K_P = 500 N/m, K_D = 100 N s/m per axis. In free motion (B_A = diag(7.76, 2.0,
    4.88) kg) ζ = K_D / (2 √(K_P b_i)) = 0.80, 1.58, 1.01; in contact along y the stiffness is
    K_P + K = 1500 N/m and ζ = 100 / (2 √(1500 · 2)) = 0.91, so the end effector settles on the
    plane without bouncing off it. The balance is y_e = (K_P x_d + K x_r)/(K_P + K) = 0.433 m,
    f_e = 33.3 N (below the 50 N of d3). At t = 0 the law asks K_P · 0.3 = 150 N on d3 and
    72.8 N on d2: both saturate (recorded).

    ``joint_limits="record"``: the report's x_d,y needs d3 = 0.3 m, beyond its 0.2 m limit
    (module docstring for this choice and the limits-respecting variants).
    """

    UNITS: ClassVar[dict[str, tuple[str, str]]] = {
        "x_d": ("m", "desired end-effector position"),
        "Kp": ("N/m", "proportional gain K_P"),
        "Kd": ("N s/m", "derivative gain K_D"),
    }

    duration: float = 3.0
    joint_limits: str = "record"
    x_d: tuple[float, ...] = (0.3, 0.5, 0.3)
    rest_position: tuple[float, ...] = (0.3, 0.4, 0.3)
    Kp: float = 500.0
    Kd: float = 100.0

    def __post_init__(self) -> None:
        super().__post_init__()
        check_vector(self, "x_d", TASK)
        check_gains(self, "Kp", "Kd", size=TASK)

    def law(self, robot: Robot) -> Compliance:
        """§11's compliance law on ``robot``."""
        return Compliance(model=robot, Kp=self.Kp, Kd=self.Kd)

    def for_robot(
        self, robot: Robot, joint: derived.Derivation, setup: dict[str, Any]
    ) -> tuple[type[RunConfig] | None, dict[str, Any]]:
        """§11 on another robot (:mod:`ppp_pin.experiments.derived`): the PD's target and
        gains, the plane in reach or beyond x_d as here; on an arm the pose task
        (:class:`~ppp_pin.experiments.arms.ArmComplianceConfig`)."""
        free = self._out_of_reach(self.x_d)

        def position(task: derived_task.TaskDerivation) -> dict[str, Any]:
            return {
                **task_plane(task, free),
                "x_d": derived.vector(task.x_d),
                "Kp": task.Kp,
                "Kd": task.Kd,
                "duration": task.settle,
            }

        def pose(pose: derived_task.PoseDerivation) -> dict[str, Any]:
            return {
                **derived_task.posture_fields(pose),
                **pose_gains(pose),
                **derived_task.pose_plane(pose, free),
                "x_d": derived.vector(wrap_angles(pose.x_d)),
                "duration": 20.0 / derived_task.ARM_OMEGA,
            }

        return derived_task.task_family(robot, joint, setup, position, ArmComplianceConfig, pose)

    def run(self, spec: ExperimentSpec, robot: Robot | None = None) -> ExperimentResult:
        return _compliance(robot_of(self, robot), spec, self)

    def loop(self, plant: Robot | None = None) -> ClosedLoop:
        """The run's closed loop for the analysis (:meth:`RunConfig.loop`): the PD at x_d against
        the plane."""
        from ppp_pin.theory.loop import ClosedLoop

        robot = robot_of(self, plant)
        q0 = start_configuration(robot, self.x_0, self)
        x_d = np.asarray(self.x_d, float)
        return ClosedLoop(robot, self.law(robot), x_d, q0, self.environment())

@dataclass(frozen=True)
class _SplineReference:
    """Per-axis cubic-spline waypoints of §12-13 (rest-to-rest where the slope changes sign)."""

    UNITS: ClassVar[dict[str, tuple[str, str]]] = {
        **TASK_SPLINE_UNITS,
    }

    times: tuple[float, ...] = WAYPOINT_TIMES
    x_waypoints: tuple[float, ...] = (0.2, 0.25, 0.3, 0.3, 0.3, 0.3)
    y_waypoints: tuple[float, ...] = (0.2, 0.22, 0.25, 0.25, 0.25, 0.25)
    z_waypoints: tuple[float, ...] = (0.2502, 0.22, 0.3, 0.3, 0.3, 0.3)
    velocities: str = "heuristic"

    def _check_reference(self) -> None:
        """Validate the times (strictly increasing), the waypoints (one per time), the rule."""
        check_waypoints(self, "x_waypoints", "y_waypoints", "z_waypoints")  # type: ignore[arg-type]
        check_choice(self, "velocities", VELOCITY_RULES)  # type: ignore[arg-type]

    def reference(self) -> Trajectory:
        """x_d(t): the per-axis cubic splines through the waypoints at ``times``."""
        return per_axis_reference(self)

    def _spline_rule(
        self,
        robot: Robot,
        joint: derived.Derivation,
        setup: dict[str, Any],
        gains: Callable[[float, Any, Any], dict[str, Any]],
        pose_family: type[RunConfig],
    ) -> tuple[type[RunConfig] | None, dict[str, Any]]:
        """§12-13 on another robot (:mod:`ppp_pin.experiments.derived`): the plane in reach or
        beyond the final x_d as here, splines through x_0, x_mid, x_d and a settling time;
        ``gains(mass, K_D, K_P)`` the family's gains from the task's inertia and gains."""
        free = self._out_of_reach(self.reference()(self.times[-1])[0])  # type: ignore[attr-defined]

        def position(task: derived_task.TaskDerivation) -> dict[str, Any]:
            spline = derived_task.task_spline(task)
            spline["duration"] = spline["times"][-1] + task.settle  # at rest after the spline
            return {
                **task_plane(task, free),
                **spline,
                **gains(task.lambda_max, task.Kd, task.Kp, derived.OMEGA),
            }

        def pose(pose: derived_task.PoseDerivation) -> dict[str, Any]:
            plain = pose_gains(pose)
            return {
                **derived_task.posture_fields(pose),
                **derived_task.pose_plane(pose, free),
                **derived_task.pose_spline(pose),
                **plain,
                **gains(
                    derived.vector(pose.mass), plain["Kd"], plain["Kp"], derived_task.ARM_OMEGA
                ),
            }

        return derived_task.task_family(robot, joint, setup, position, pose_family, pose)


@dataclass(frozen=True)
class ImpedanceConfig(_SplineReference, ContactConfig):
    """§12: splines through the report's waypoints; plane y_r = 0.26 m (free) or 0.23 m (contact).

    Reference: times (0, 1, 2.5, 3, 3.5, 4) s (the report gives none) with the "heuristic"
    velocities (zero where the slope changes sign or vanishes): the reference never overshoots
    the held waypoints (continuous accelerations would overshoot y = 0.25 m by 0.4 mm and
    z = 0.3 m by 1.9 mm), and the rise of z from 0.22 to 0.3 m in 1.5 s needs 0.21 m/s², half
    of the 0.44 m/s² the saturated d2 leaves over gravity.

    Gains: M_d = 1 kg, K_D = 60 N s/m, K_P = 500 N/m per axis: the impedance
    M_d ẍ̃ + K_D ẋ̃ + K_P x̃ = h_A has ω_n = 22 rad/s, ζ = 1.34 in free motion and, with the
    environment in series (K_P + K = 1500 N/m), ζ = 0.77 in contact. Contact balance
    y_e = (500 · 0.25 + 1000 · 0.23)/1500 = 0.2367 m, f_e = 6.7 N.
    """

    UNITS: ClassVar[dict[str, tuple[str, str]]] = {
        "Md": ("kg", "desired inertia M_d"),
        "Kd": ("N s/m", "desired damping K_D of the impedance"),
        "Kp": ("N/m", "desired stiffness K_P of the impedance"),
    }

    duration: float = 5.0
    rest_position: tuple[float, ...] = (0.2, 0.23, 0.2502)
    Md: float = 1.0
    Kd: float = 60.0
    Kp: float = 500.0

    def __post_init__(self) -> None:
        super().__post_init__()
        self._check_reference()
        check_gains(self, "Md", "Kd", "Kp", size=TASK, positive=("Md",))

    def law(self, robot: Robot) -> Impedance:
        """§12's impedance law on ``robot``."""
        return Impedance(model=robot, Md=self.Md, Kd=self.Kd, Kp=self.Kp)

    def for_robot(
        self, robot: Robot, joint: derived.Derivation, setup: dict[str, Any]
    ) -> tuple[type[RunConfig] | None, dict[str, Any]]:
        """§12 on another robot: M_d the task's inertia bound, K_D, K_P the task gains (on an
        arm :class:`~ppp_pin.experiments.arms.ArmImpedanceConfig`)."""

        def gains(mass: Any, Kd: Any, Kp: Any, omega: float) -> dict[str, Any]:
            return {"Md": mass, "Kd": Kd, "Kp": Kp}

        return self._spline_rule(robot, joint, setup, gains, ArmImpedanceConfig)

    def run(self, spec: ExperimentSpec, robot: Robot | None = None) -> ExperimentResult:
        return _impedance(robot_of(self, robot), spec, self)

@dataclass(frozen=True)
class AdmittanceConfig(_SplineReference, ContactConfig):
    """§13: y waypoints (0.2, 0.22, 0.3, …); rest (0.3, 0.31, 0.3) m free, y_r = 0.26 m contact.

    Same times and velocity rule as :class:`ImpedanceConfig`. The compliant frame has the
    impedance's parameters, M_t = 1 kg, K_Dt = 60 N s/m, K_Pt = 500 N/m, so §12 and §13 can
    be compared: contact balance y_e = (500 · 0.3 + 1000 · 0.26)/1500 = 0.2733 m, f_e = 13.3 N.
    The inner motion loop must be faster than Σ_t: K_P = 2500 1/s², K_D = 100 1/s, critically
    damped at 50 rad/s; the four closed-loop poles in contact are then −30 ± 24.5j (Σ_t with
    the environment) and −50 (double, the motion loop).
    """

    UNITS: ClassVar[dict[str, tuple[str, str]]] = {
        "Mt": ("kg", "inertia M_t of the compliant frame Σ_t"),
        "Kdt": ("N s/m", "damping K_Dt of the compliant frame"),
        "Kpt": ("N/m", "stiffness K_Pt of the compliant frame"),
        "Kp": ("1/s²", "proportional gain K_P of the inner motion loop"),
        "Kd": ("1/s", "derivative gain K_D of the inner motion loop"),
    }

    duration: float = 5.0
    y_waypoints: tuple[float, ...] = (0.2, 0.22, 0.3, 0.3, 0.3, 0.3)
    rest_position: tuple[float, ...] = (0.3, 0.26, 0.3)
    Mt: float = 1.0
    Kdt: float = 60.0
    Kpt: float = 500.0
    Kp: float = 2500.0
    Kd: float = 100.0

    def __post_init__(self) -> None:
        super().__post_init__()
        self._check_reference()
        check_gains(self, "Mt", "Kdt", "Kpt", "Kp", "Kd", size=TASK, positive=("Mt",))

    def law(self, robot: Robot) -> Admittance:
        """§13's admittance law (compliant frame and motion loop) on ``robot``."""
        return Admittance(
            model=robot, Mt=self.Mt, Kdt=self.Kdt, Kpt=self.Kpt, Kp=self.Kp, Kd=self.Kd
        )

    def for_robot(
        self, robot: Robot, joint: derived.Derivation, setup: dict[str, Any]
    ) -> tuple[type[RunConfig] | None, dict[str, Any]]:
        """§13 on another robot: Σ_t with the impedance's numbers, the inner motion loop at
        5 ω, ζ = 1 (on an arm :class:`~ppp_pin.experiments.arms.ArmAdmittanceConfig`)."""

        def gains(mass: Any, Kd: Any, Kp: Any, omega: float) -> dict[str, Any]:
            return {
                "Mt": mass,
                "Kdt": Kd,
                "Kpt": Kp,
                "Kp": (5 * omega) ** 2,
                "Kd": 2 * derived.ZETA * 5 * omega,
            }

        return self._spline_rule(robot, joint, setup, gains, ArmAdmittanceConfig)

    def run(self, spec: ExperimentSpec, robot: Robot | None = None) -> ExperimentResult:
        return _admittance(robot_of(self, robot), spec, self)



# --- the five schemes --------------------------------------------------------------------


def _compliance(robot: Robot, spec: ExperimentSpec, config: ComplianceConfig) -> ExperimentResult:
    environment = config.environment()
    law = config.law(robot)
    controller = TaskTracking(law=law, reference=Constant(config.x_d))
    q0 = start_configuration(robot, config.x_0, config)
    sim = simulate(robot, controller, q0, environment=environment, settings=config)
    predicted = spring_balance(law.Kp, config.x_d, environment)
    metrics = {**tracking_metrics(sim), **contact_metrics(sim, predicted)}
    checked = {"set point x_d": config.x_d, "predicted equilibrium": predicted}
    notes = contact_notes(robot, config, sim, checked)
    return family_result(spec, config, robot, sim, law.gains(), metrics, notes)


def _impedance(robot: Robot, spec: ExperimentSpec, config: ImpedanceConfig) -> ExperimentResult:
    environment = config.environment()
    law = config.law(robot)
    reference = config.reference()
    controller = TaskTracking(law=law, reference=reference)
    q0 = start_configuration(robot, config.x_0, config)
    sim = simulate(robot, controller, q0, environment=environment, settings=config)
    x_final = reference(config.times[-1])[0]
    predicted = spring_balance(law.Kp, x_final, environment)
    metrics = {**tracking_metrics(sim), **contact_metrics(sim, predicted)}
    checked = {"final x_d": x_final, "predicted equilibrium": predicted}
    notes = contact_notes(robot, config, sim, checked)
    return family_result(spec, config, robot, sim, law.gains(), metrics, notes)


def _admittance(robot: Robot, spec: ExperimentSpec, config: AdmittanceConfig) -> ExperimentResult:
    environment = config.environment()
    law = config.law(robot)
    reference = config.reference()
    controller = AdmittanceController(law=law, reference=reference)
    q0 = start_configuration(robot, config.x_0, config)
    sim = simulate(robot, controller, q0, environment=environment, settings=config)
    x_final = reference(config.times[-1])[0]
    predicted = spring_balance(law.Kpt, x_final, environment)
    window = settling.steady_window(len(sim.t), sim.settings.dt)
    metrics = {
        **tracking_metrics(sim),
        **contact_metrics(sim, predicted),
        "steady_x_t": sim.signals["x_t"][window].mean(axis=0),
        "max_abs_x_t_minus_x_e": np.max(np.abs(sim.signals["x_t"] - sim.x), axis=0),
    }
    checked = {"final x_d": x_final, "predicted equilibrium": predicted}
    notes = contact_notes(robot, config, sim, checked)
    return family_result(spec, config, robot, sim, law.gains(), metrics, notes)


EXPERIMENTS = (
    ExperimentSpec(
        "compliance_free", 11, (18,),
        "Compliance control, environment out of reach (rest 0.51 m)",
        partial(ComplianceConfig, rest_position=(0.3, 0.51, 0.3)),
        claims=("balance",),
    ),
    ExperimentSpec(
        "compliance_contact", 11, (19,), "Compliance control in contact (rest 0.4 m)",
        ComplianceConfig, claims=("balance",),
    ),
    ExperimentSpec(
        "impedance_free", 12, (22,), "Impedance control, free motion",
        partial(ImpedanceConfig, rest_position=(0.2, 0.26, 0.2502)),
        claims=("balance",),
    ),
    ExperimentSpec(
        "impedance_contact", 12, (23,), "Impedance control in contact",
        ImpedanceConfig, claims=("balance",),
    ),
    ExperimentSpec(
        "admittance_free", 13, (26,), "Admittance control, free motion",
        partial(AdmittanceConfig, rest_position=(0.3, 0.31, 0.3)),
        claims=("balance",),
    ),
    ExperimentSpec(
        "admittance_contact", 13, (27,), "Admittance control in contact",
        AdmittanceConfig, claims=("balance",),
    ),
    ExperimentSpec(
        "force_control", 14, (30, 31), "Force control with inner position loop",
        ForceControlConfig, claims=("force",),
    ),
    ExperimentSpec(
        "parallel_force_position", 15, (34, 35), "Parallel force/position control",
        ParallelForcePositionConfig,
        claims=("force_position",),
    ),
)
