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
    ForceControl,
    ForceController,
    Impedance,
)
from ppp_pin.control.operational import TaskTracking
from ppp_pin.experiments import derived
from ppp_pin.experiments._base import (
    TASK_SPLINE_UNITS,
    ExperimentResult,
    ExperimentSpec,
    RunConfig,
    check_choice,
    check_gains,
    check_plane,
    check_scalar,
    check_vector,
    check_waypoints,
    elastic_plane,
    final_set_point,
    on_robot,
    robot_of,
    saturation_notes,
    x_0_follows_start,
)
from ppp_pin.experiments.arms import (
    ArmAdmittanceConfig,
    ArmComplianceConfig,
    ArmForceConfig,
    ArmImpedanceConfig,
    ArmParallelConfig,
)
from ppp_pin.experiments.operational import (
    REPORT_START,
    TASK,
    limit_notes,
    per_axis_reference,
    start_configuration,
    tracking_metrics,
)
from ppp_pin.robot import Robot
from ppp_pin.rotations import wrap_angles
from ppp_pin.sim import SimulationResult, simulate
from ppp_pin.sim.environment import ElasticPlane, force_balance, spring_balance
from ppp_pin.state import RobotState
from ppp_pin.trajectory import VELOCITY_RULES, Constant, CubicSpline, Trajectory

if TYPE_CHECKING:
    from ppp_pin.theory.loop import ClosedLoop

__all__ = [
    "EXPERIMENTS",
    "AdmittanceConfig",
    "ComplianceConfig",
    "ContactConfig",
    "ForceControlConfig",
    "ImpedanceConfig",
    "ParallelForcePositionConfig",
]

ENVIRONMENT_STIFFNESS = 1000.0
CONTACT_NORMAL = (0.0, 1.0, 0.0)
#: Times of the six waypoints of §12 and §13 (the report gives none), see ImpedanceConfig.
WAYPOINT_TIMES = (0.0, 1.0, 2.5, 3.0, 3.5, 4.0)


@dataclass(frozen=True)
class ContactConfig(RunConfig):
    """The environment and the start shared by sections 11-15.

    Attributes:
        x_0: initial end-effector position [m].
        stiffness: environment stiffness K [N/m] (module docstring for the choice).
        normal: contact normal n, pointing into the environment.
        rest_position: a point x_r of the undeformed plane [m] (only n·x_r matters).
    """

    UNITS: ClassVar[dict[str, tuple[str, str]]] = {
        "x_0": ("m", "initial end-effector position"),
        "stiffness": ("N/m", "stiffness K of the elastic contact plane"),
        "normal": ("-", "unit normal n of the plane, pointing into it"),
        "rest_position": ("m", "a point x_r of the undeformed plane"),
    }

    x_0: tuple[float, ...] = REPORT_START
    stiffness: float = ENVIRONMENT_STIFFNESS
    normal: tuple[float, ...] = CONTACT_NORMAL
    rest_position: tuple[float, ...] = (0.3, 0.4, 0.3)

    def __post_init__(self) -> None:
        super().__post_init__()
        check_vector(self, "x_0", TASK)
        check_plane(self)

    def refused_overrides(self) -> dict[str, str]:
        """A derived set-up starts at q_start and x_0 = FK(q_start) follows it
        (:func:`~ppp_pin.experiments.derived.follow_start`): x_0 is not set there."""
        return {**super().refused_overrides(), **x_0_follows_start(self)}

    def environment(self) -> ElasticPlane:
        return elastic_plane(self)

    def loop(self, plant: Robot | None = None) -> ClosedLoop:
        """The run's closed loop for the analysis (:meth:`RunConfig.loop`): the law
        against the plane at the reference's end (a family with a set point says its own)."""
        from ppp_pin.theory.loop import ClosedLoop

        robot = robot_of(self, plant)
        x_d, moving = final_set_point(self.reference(), self.duration)  # type: ignore[attr-defined]
        q0 = start_configuration(robot, self.x_0, self)
        law = self.law(robot)  # type: ignore[attr-defined]
        return ClosedLoop(robot, law, x_d, q0, self.environment(), time_varying=moving)

    def _out_of_reach(self, target: Any) -> bool:
        """Whether the plane lies beyond ``target`` [m] along its normal (a "free" variant: on
        another robot its plane is put beyond the target too, :func:`_plane`)."""
        n = np.asarray(self.normal, dtype=float)
        return bool(n @ np.asarray(self.rest_position) > n @ np.asarray(target, dtype=float))


def _plane(task: derived.TaskDerivation, free: bool) -> dict[str, Any]:
    """The start and the plane of a position-task family on another robot (module docstring
    of :mod:`ppp_pin.experiments.derived`): K = 2 K_P, rest beyond (``free``) or before x_d."""
    return {
        "x_0": derived.vector(task.x_0),
        **derived.plane_fields(task.x_0, task.step, 2.0 * task.Kp, free),
    }


def _pose_gains(pose: derived.PoseDerivation) -> dict[str, Any]:
    return {"Kp": derived.vector(pose.Kp), "Kd": derived.vector(pose.Kd)}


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

        def position(task: derived.TaskDerivation) -> dict[str, Any]:
            return {
                **_plane(task, free),
                "x_d": derived.vector(task.x_d),
                "Kp": task.Kp,
                "Kd": task.Kd,
                "duration": task.settle,
            }

        def pose(pose: derived.PoseDerivation) -> dict[str, Any]:
            return {
                **derived.posture_fields(pose),
                **_pose_gains(pose),
                **derived.pose_plane(pose, free),
                "x_d": derived.vector(wrap_angles(pose.x_d)),
                "duration": 20.0 / derived.ARM_OMEGA,
            }

        return derived.task_family(robot, joint, setup, position, ArmComplianceConfig, pose)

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

        def position(task: derived.TaskDerivation) -> dict[str, Any]:
            spline = derived.task_spline(task)
            spline["duration"] = spline["times"][-1] + task.settle  # at rest after the spline
            return {
                **_plane(task, free),
                **spline,
                **gains(task.lambda_max, task.Kd, task.Kp, derived.OMEGA),
            }

        def pose(pose: derived.PoseDerivation) -> dict[str, Any]:
            plain = _pose_gains(pose)
            return {
                **derived.posture_fields(pose),
                **derived.pose_plane(pose, free),
                **derived.pose_spline(pose),
                **plain,
                **gains(derived.vector(pose.mass), plain["Kd"], plain["Kp"], derived.ARM_OMEGA),
            }

        return derived.task_family(robot, joint, setup, position, pose_family, pose)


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

@dataclass(frozen=True)
class ForceControlConfig(ContactConfig):
    """§14: f_d = 1 N along y against the plane y_r = 0.3 m; at rest K x_e = K x_r + f_d.

    Gains: M_d = 1 kg, K_D = 120 N s/m, K_P = 900 N/m (inner loop ω_n = 30 rad/s, ζ = 2),
    K_F = 0.005 m/N, K_I = 0.1 m/(N s). In contact the loop's poles, roots of
    M_d s³ + K_D s² + K_P (1 + K_F K) s + K_P K_I K, are −43.3 and −38.4 ± 24.7j (ζ = 0.84);
    K_I is a seventh of the stability bound K_D (1 + K_F K)/(M_d K) = 0.72 m/(N s). Before
    contact f_e = 0, so x_F rises at K_I f_d = 0.1 m/s: the 0.1 m gap closes in about 1 s.

    Integrator: bumpless start, x_I(0) = x_e(0) − K_F f_d, so x_F(0) = x_e(0). Along x and z
    the environment gives no force and f_d has none, so f_d − f_e = 0 there, x_F keeps its
    initial value and the end effector holds x_0 along those axes.
    """

    UNITS: ClassVar[dict[str, tuple[str, str]]] = {
        "f_d": ("N", "desired contact force f_d"),
        "Md": ("kg", "desired inertia M_d"),
        "Kd": ("N s/m", "damping K_D of the inner position loop (with M_d)"),
        "Kp": ("N/m", "stiffness K_P of the inner position loop (with M_d)"),
        "Kf": ("m/N", "proportional force gain K_F of C_F = K_F + K_I/s"),
        "Ki": ("m/(N s)", "integral force gain K_I of C_F"),
        "x_I0": ("m", "initial state x_I(0) of the force integrator; null: bumpless start"),
    }

    duration: float = 3.0
    rest_position: tuple[float, ...] = (0.2, 0.3, 0.2502)
    f_d: tuple[float, ...] = (0.0, 1.0, 0.0)
    Md: float = 1.0
    Kd: float = 120.0
    Kp: float = 900.0
    Kf: float = 0.005
    Ki: float = 0.1
    x_I0: tuple[float, ...] | None = None

    def __post_init__(self) -> None:
        super().__post_init__()
        check_vector(self, "f_d", TASK)
        check_vector(self, "x_I0", TASK, optional=True)
        check_gains(self, "Md", "Kd", "Kp", "Kf", "Ki", size=TASK, positive=("Md",))

    #: §15's parallel scheme (x_d + x_F) instead of §14's x_F alone.
    PARALLEL: ClassVar[bool] = False

    def law(self, robot: Robot) -> ForceControl:
        """§14's force control on ``robot`` (§15's parallel scheme for
        :class:`ParallelForcePositionConfig`)."""
        return ForceControl(
            model=robot,
            Md=self.Md,
            Kd=self.Kd,
            Kp=self.Kp,
            Kf=self.Kf,
            Ki=self.Ki,
            parallel=self.PARALLEL,
        )

    def for_robot(
        self, robot: Robot, joint: derived.Derivation, setup: dict[str, Any]
    ) -> tuple[type[RunConfig] | None, dict[str, Any]]:
        """§14 (§15) on another robot (:mod:`ppp_pin.experiments.derived`): the plane at
        x_0 + 0.5 Δx, K = 2 K_P, f_d = 0.05 K_P |Δx| along n, M_d the task's inertia bound,
        the inner loop at 3 ω with ζ = 2, K_F = 5 / K, K_I a seventh of the stability bound;
        §15 holds x_d = x_0 (on an arm :class:`~ppp_pin.experiments.arms.ArmForceConfig`,
        :class:`~ppp_pin.experiments.arms.ArmParallelConfig`)."""
        parallel = self.PARALLEL

        def position(task: derived.TaskDerivation) -> dict[str, Any]:
            plane = _plane(task, free=False)
            lam, omega, x_0, step = task.lambda_max, derived.OMEGA, task.x_0, task.step
            stiffness = plane["stiffness"]
            Kd = 2 * 2.0 * lam * 3 * omega
            Kf = 5.0 / stiffness
            force = {
                **plane,
                "rest_position": derived.vector(x_0 + 0.5 * step),
                "f_d": derived.vector(0.05 * task.Kp * np.linalg.norm(step) * task.normal),
                "Md": lam,
                "Kp": lam * (3 * omega) ** 2,
                "Kd": Kd,
                "Kf": Kf,
                "Ki": Kd * (1 + Kf * stiffness) / (lam * stiffness) / 7.0,
                "duration": 2.0,
            }
            if parallel:
                force.update({"x_d": derived.vector(x_0), "x_d_ramp": 0.0, "x_I0": None})
            return force

        def pose(pose: derived.PoseDerivation) -> dict[str, Any]:
            plane = derived.pose_plane(pose, free=False)
            stiffness, step = plane["stiffness"], pose.step
            Kf = 5.0 / stiffness
            Kd = 2 * 2.0 * 3 * derived.ARM_OMEGA  # per unit of M_d: ζ = 2 at 3 ω
            force = {
                **derived.posture_fields(pose),
                **plane,
                "rest_position": derived.vector(pose.x_0[:3] + 0.5 * step),
                "f_d": 0.05 * float(pose.Kp[0]) * float(np.linalg.norm(step)),
                "Md": derived.vector(pose.mass),
                "Kp": derived.vector(pose.mass * (3 * derived.ARM_OMEGA) ** 2),
                "Kd": derived.vector(pose.mass * Kd),
                "Kf": Kf,
                "Ki": Kd * (1 + Kf * stiffness) / stiffness / 7.0,
                "duration": 2.0,
            }
            if parallel:
                force["x_d"] = derived.vector(pose.x_0)
            return force

        family = ArmParallelConfig if parallel else ArmForceConfig
        return derived.task_family(robot, joint, setup, position, family, pose)

    def run(self, spec: ExperimentSpec, robot: Robot | None = None) -> ExperimentResult:
        return _force(robot_of(self, robot), spec, self)

    def loop(self, plant: Robot | None = None) -> ClosedLoop:
        """The run's closed loop for the analysis (:meth:`RunConfig.loop`): f_d, the integrator's
        start as the run's (§15: the final set point of the ramp)."""
        from ppp_pin.theory.loop import ClosedLoop

        robot = robot_of(self, plant)
        environment = self.environment()
        q0 = start_configuration(robot, self.x_0, self)
        law = self.law(robot)
        f_d = np.asarray(self.f_d, float)
        x_e0 = RobotState(robot, q0).position
        h0 = environment.force(x_e0)
        x_d, moving, offset = None, None, x_e0
        if self.PARALLEL:
            reference = self.x_d_reference()  # type: ignore[attr-defined]
            constant = isinstance(reference, Constant)
            x_d = (
                np.asarray(self.x_d, float)  # type: ignore[attr-defined]
                if constant
                else final_set_point(reference, self.duration)[0]
            )
            if not constant:
                moving = (
                    f"time-varying reference: x_d ramps for {self.x_d_ramp:g} s; the loop is "  # type: ignore[attr-defined]
                    "analysed at its final set point"
                )
            offset = x_e0 - np.asarray(reference(0.0)[0], float)
        x_I0 = (
            np.asarray(self.x_I0, float)
            if self.x_I0 is not None
            else offset - law.Kf @ (f_d - h0)
        )
        return ClosedLoop(
            robot, law, x_d, q0, environment, f_d=f_d, x_I0=x_I0, time_varying=moving
        )

@dataclass(frozen=True)
class ParallelForcePositionConfig(ForceControlConfig):
    """§15: f_d = 1 N along y, x_d = 0.3 m along x and 0.1 m along z (the report's "0.1 along x"
    is a typo for z), plane y_r = 0.3 m. Gains as :class:`ForceControlConfig`.

    x_d,y = 0.2 m, the start, so the position loop does not push along the constrained axis
    at t = 0; whatever its value, the integral of C_F absorbs it there (x_d is a disturbance
    along Image(K)). The integrator starts at x_I(0) = 0: along x and z f_d − f_e = 0, so
    x_F = 0 and x_e → x_d there.

    x_d is reached along a rest-to-rest cubic lasting ``x_d_ramp`` = 2 s (0 gives the bare
    set point): z must descend 0.15 m, and stopping a descent needs an upward acceleration;
    d2 has only 0.44 m/s² of it over gravity within ±50 N. Under a set-point step the inner
    loop would drive z down at 20 m/s² and could not stop it before z = 0 (d2's lower limit);
    along the cubic the deceleration is 6 · 0.15 / 2² = 0.23 m/s².
    """

    UNITS: ClassVar[dict[str, tuple[str, str]]] = {
        "x_d": ("m", "desired end-effector position"),
        "x_d_ramp": ("s", "duration of the rest-to-rest cubic from x_0 to x_d (0: a step)"),
    }

    duration: float = 4.0
    x_d: tuple[float, ...] = (0.3, 0.2, 0.1)
    x_d_ramp: float = 2.0
    x_I0: tuple[float, ...] | None = (0.0, 0.0, 0.0)

    PARALLEL: ClassVar[bool] = True

    def __post_init__(self) -> None:
        super().__post_init__()
        check_vector(self, "x_d", TASK)
        check_scalar(self, "x_d_ramp", minimum=0.0)

    def x_d_reference(self) -> Trajectory:
        """x_d(t): a rest-to-rest cubic from x_0 to x_d over ``x_d_ramp``, or the set point."""
        if self.x_d_ramp == 0:
            return Constant(self.x_d)
        return CubicSpline(times=(0.0, self.x_d_ramp), waypoints=(self.x_0, self.x_d))


# --- steady states and metrics ---------------------------------------------------------------




def _contact_metrics(sim: SimulationResult, predicted: np.ndarray) -> dict[str, Any]:
    window = settling.steady_window(len(sim.t), sim.settings.dt)
    env = sim.environment
    normal = env.n if env is not None else np.array(CONTACT_NORMAL)
    force = sim.h_e @ normal
    return {
        "steady_x_e": sim.x[window].mean(axis=0),
        "predicted_steady_x_e": predicted,
        "steady_force": float(force[window].mean()),
        "predicted_steady_force": 0.0
        if env is None
        else float(np.linalg.norm(env.force(predicted))),
        "max_force": float(force.max()),
        "contact_fraction": float(np.mean(force > 0.0)),
    }


def _result(
    robot: Robot,
    spec: ExperimentSpec,
    config: ContactConfig,
    sim: SimulationResult,
    controller: dict[str, Any],
    metrics: dict[str, Any],
    checked: dict[str, Any],
    notes: tuple[str, ...] = (),
    arrays: dict[str, np.ndarray] | None = None,
) -> ExperimentResult:
    limit = limit_notes(robot, checked)
    if limit and config.joint_limits == "record":
        limit.append(
            "joint_limits='record': the report's model had no end stops, so the run goes on "
            "beyond the limit and the excursion is in limit_events"
        )
    return ExperimentResult(
        spec=spec,
        robot=robot.name,
        sim=sim,
        controller=controller,
        config=config,
        environment=sim.environment.to_dict() if sim.environment is not None else None,
        metrics=metrics,
        notes=(*limit, *notes, *saturation_notes(sim)),
        arrays=arrays or {},
        **on_robot(config, robot),
    )


# --- the five schemes --------------------------------------------------------------------


def _compliance(robot: Robot, spec: ExperimentSpec, config: ComplianceConfig) -> ExperimentResult:
    environment = config.environment()
    law = config.law(robot)
    controller = TaskTracking(law=law, reference=Constant(config.x_d))
    q0 = start_configuration(robot, config.x_0, config)
    sim = simulate(robot, controller, q0, environment=environment, settings=config)
    predicted = spring_balance(law.Kp, config.x_d, environment)
    metrics = {**tracking_metrics(sim), **_contact_metrics(sim, predicted)}
    checked = {"set point x_d": config.x_d, "predicted equilibrium": predicted}
    return _result(robot, spec, config, sim, law.gains(), metrics, checked)


def _impedance(robot: Robot, spec: ExperimentSpec, config: ImpedanceConfig) -> ExperimentResult:
    environment = config.environment()
    law = config.law(robot)
    reference = config.reference()
    controller = TaskTracking(law=law, reference=reference)
    q0 = start_configuration(robot, config.x_0, config)
    sim = simulate(robot, controller, q0, environment=environment, settings=config)
    x_final = reference(config.times[-1])[0]
    predicted = spring_balance(law.Kp, x_final, environment)
    metrics = {**tracking_metrics(sim), **_contact_metrics(sim, predicted)}
    checked = {"final x_d": x_final, "predicted equilibrium": predicted}
    return _result(robot, spec, config, sim, law.gains(), metrics, checked)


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
        **_contact_metrics(sim, predicted),
        "steady_x_t": sim.signals["x_t"][window].mean(axis=0),
        "max_abs_x_t_minus_x_e": np.max(np.abs(sim.signals["x_t"] - sim.x), axis=0),
    }
    checked = {"final x_d": x_final, "predicted equilibrium": predicted}
    return _result(robot, spec, config, sim, law.gains(), metrics, checked)


def _force(robot: Robot, spec: ExperimentSpec, config: ForceControlConfig) -> ExperimentResult:
    environment = config.environment()
    law = config.law(robot)
    parallel = law.parallel
    x_d = config.x_d_reference() if parallel else None  # type: ignore[attr-defined]
    controller = ForceController(law=law, f_d=Constant(config.f_d), x_d=x_d, x_I0=config.x_I0)
    q0 = start_configuration(robot, config.x_0, config)
    sim = simulate(robot, controller, q0, environment=environment, settings=config)
    window = settling.steady_window(len(sim.t), sim.settings.dt)
    K_matrix = environment.stiffness * np.outer(environment.n, environment.n)
    f_d = np.asarray(config.f_d, dtype=float)
    x_r = np.asarray(environment.rest_position)
    if parallel:
        identity = "x_e = x_d + C_F (K (x_r - x_e) + f_d)"
        lhs, rhs = sim.x, sim.signals["x_d"] + sim.signals["x_F"]
    else:
        identity = "K x_e = K x_r + f_d"
        lhs, rhs = sim.x @ K_matrix.T, np.broadcast_to(K_matrix @ x_r + f_d, sim.x.shape)
    n = environment.n
    held = config.x_d if parallel else config.x_0  # type: ignore[attr-defined]
    predicted = force_balance(held, f_d, environment)
    metrics = {
        **_contact_metrics(sim, predicted),
        "steady_force_error": float(n @ f_d - (sim.h_e[window] @ n).mean()),
        "identity": identity,
        "identity_lhs_steady": lhs[window].mean(axis=0),
        "identity_rhs_steady": rhs[window].mean(axis=0),
        "identity_residual_steady": (lhs[window] - rhs[window]).mean(axis=0),
    }
    if parallel:
        metrics.update(tracking_metrics(sim))
    checked = {"predicted equilibrium": predicted}
    x_I0 = sim.signals["x_F"][0] - law.Kf @ law.force_error(sim.signals["f_d"][0], sim.h_e[0])
    notes = (f"integrator initial state x_I(0) = {np.round(x_I0, 6).tolist()} m",)
    arrays = {"identity_lhs": np.asarray(lhs), "identity_rhs": np.asarray(rhs)}
    return _result(robot, spec, config, sim, law.gains(), metrics, checked, notes, arrays)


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
