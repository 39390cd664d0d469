"""Beyond the report: the same laws, simulator and result files on a UR5 and a Panda.

Two arms of example-robot-data, where B, C, g and J_A depend on the configuration and the
orientation matters (issue 8):

- UR5 (``ur_description/urdf/ur5_robot.urdf``, frame ``tool0``): 6-DoF, non-redundant; the pose
  task x = (p, φ) with ZYZ Euler angles φ = (φ, θ, ψ) makes J_A square.
- Panda (``panda_description/urdf/panda.urdf``, frame ``panda_hand_tcp``, the fingers locked
  at 0 with :func:`ppp_pin.robot.load_robot`'s ``locked_joints``): 7-DoF, redundant for the
  pose task; the operational laws then use the dynamically consistent inverse and a
  null-space posture term, stated in :mod:`ppp_pin.control.redundancy`:
  τ = B J_A^# (a − J̇_A q̇) + n + (I − J_Aᵀ J_A^{#T}) τ_0, J_A^# = B⁻¹J_Aᵀ(J_A B⁻¹ J_Aᵀ)⁻¹,
  τ_0 = −K_null (q − q_posture) − D_null q̇.

Common decisions (recorded in every result):

- Torques saturate at the URDF effort limits (``torque_limit=None``): UR5 150 N m on the
  first three joints, 28 N m on the wrist; Panda 87 N m and 12 N m. Gravity is Pinocchio's
  default, (0, 0, −9.81) m/s²; the plant includes the URDF joint damping (Panda 0.003 N m s).
- Kinematic singularities: every operational law inverts J_A through
  :class:`~ppp_pin.control.redundancy.Redundancy` with the threshold ``singular_threshold``
  μ_0 = 0.02 on μ_min = λ_min(J_A B⁻¹ J_Aᵀ). Away from singularities μ_min ≈ 0.09-0.10 for
  both arms, so the damping is off and the law is exact; near one (for the UR5's wrist
  μ_min < μ_0 for |q5| ≲ 0.14 rad) the inverse is damped. Each result logs ``mu_min`` and
  ``task_damping`` (δ²) per sample (npz), and its metrics and notes say when δ > 0.
- Representation singularity: the ZYZ angles are singular at θ = 0, π (a tool pointing
  straight up or down). The analytical orientation error φ_d − φ_e is meaningless there, so
  the experiments keep away from it: every pose reference is checked before the run,
  |sin θ_d| ≥ ``min_sin_theta`` = 0.3 along the whole reference, or the run is refused
  (:class:`~ppp_pin.errors.ExperimentError`); the tools are tilted accordingly (UR5: tool
  axis horizontal, θ = π/2; Panda: tilted 0.6 rad from vertical, θ = 2.54). Each pose run
  logs ``phi`` (φ_e) and ``phi_d`` (rad, (N, 3)) and records min |sin θ_e| in its metrics;
  ``x_d``, ``dx_d``, ``ddx_d`` (and ``f_d``) are the position (force) parts, (N, 3).
- Every run starts on its reference (the first waypoint is the pose of ``q0``), as §7 and
  §10 do: with the exact model the tracking error is then only that of the 1 ms sampling.
- Durations are a few seconds (an arm step costs ~0.5 ms): ``ppp-pin report`` stays fast.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import partial
from typing import TYPE_CHECKING, ClassVar

import numpy as np

from ppp_pin import settling
from ppp_pin.control.interaction import ForceControl, ForceController
from ppp_pin.control.joint import JointInverseDynamics, JointTracking
from ppp_pin.control.operational import task_error, task_pose
from ppp_pin.control.redundancy import Redundancy
from ppp_pin.errors import ExperimentError
from ppp_pin.experiments.arm_base import (
    ARMS,
    JOINT_WAYPOINTS,
    PANDA_POSTURE,
    POSE,
    POSTURE_UNITS,
    START,
    ArmConfig,
    arm_result,
    arm_start,
    check_set_point,
    load_arm,
    pose_reference,
    pose_setup,
    posture_metrics,
    singularity_report,
    task_diagnostics,
)
from ppp_pin.experiments.arms_pose import (
    ArmAdmittanceConfig,
    ArmComplianceConfig,
    ArmImpedanceConfig,
    ArmPDConfig,
    ArmPoseConfig,
)
from ppp_pin.experiments.common import FORCE_LOOP_UNITS, PlaneFields
from ppp_pin.experiments.configuration import (
    ACCELERATION_GAINS,
    JOINT_POSITION,
    ExperimentSpec,
    check_gains,
    check_scalar,
    check_vector,
)
from ppp_pin.experiments.result import ExperimentResult
from ppp_pin.robot import Robot
from ppp_pin.sim import simulate
from ppp_pin.sim.environment import force_balance
from ppp_pin.state import RobotState
from ppp_pin.trajectory import Constant, CubicSpline

if TYPE_CHECKING:
    from ppp_pin.theory.loop import ClosedLoop

__all__ = [
    "ARMS",
    "EXPERIMENTS",
    "START",
    "ArmAdmittanceConfig",
    "ArmComplianceConfig",
    "ArmConfig",
    "ArmForceConfig",
    "ArmImpedanceConfig",
    "ArmJointInverseDynamicsConfig",
    "ArmPDConfig",
    "ArmParallelConfig",
    "ArmPoseConfig",
    "check_set_point",
    "load_arm",
    "pose_reference",
    "pose_setup",
]


@dataclass(frozen=True)
class ArmJointInverseDynamicsConfig(ArmConfig):
    """§7's law on the UR5: cubic splines in joint space from q0 through ``waypoints``.

    Waypoints (rad) at ``times`` (0, 1, 2) s after q0 (None: the arm's own,
    :data:`JOINT_WAYPOINTS`): ±0.3-0.5 rad on every joint, continuous
    accelerations, zero end velocities. Gains K_p = 400 1/s², K_d = 40 1/s: each joint's error
    ë + K_d ė + K_p e = 0 is critically damped at 20 rad/s; the peak torques stay within the
    effort limits (gravity takes ≈ 26 N m of the shoulder's 150).
    """

    UNITS: ClassVar[dict[str, tuple[str, str]]] = {
        "times": ("s", "instants of the waypoints, strictly increasing"),
        "waypoints": (JOINT_POSITION, "joint waypoints, one configuration per time after q0"),
        **ACCELERATION_GAINS,
    }

    times: tuple[float, ...] = (0.0, 1.0, 2.0)
    waypoints: tuple[tuple[float, ...], ...] | None = None
    Kp: float = 400.0
    Kd: float = 40.0

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.waypoints is None:
            object.__setattr__(self, "waypoints", JOINT_WAYPOINTS[self.arm])
        if self.nv is not None:
            self._check_waypoints(self.nv)
            check_gains(self, "Kp", "Kd", size=self.nv)

    def refused_overrides(self) -> dict[str, str]:
        """The joint-space law inverts no J_A and follows no pose reference."""
        unused = "the joint-space law inverts no J_A and follows no pose reference"
        return {
            **super().refused_overrides(),
            "singular_threshold": unused,
            "min_sin_theta": unused,
        }

    def law(self, robot: Robot) -> JointInverseDynamics:
        """§7's law on the arm."""
        return JointInverseDynamics(model=robot, Kp=self.Kp, Kd=self.Kd)

    def run(self, spec: ExperimentSpec, robot: Robot | None = None) -> ExperimentResult:
        if robot is not None:
            raise ExperimentError(f"{spec.name!r} runs on its own robot only, not on a given one")
        return _joint(spec, self)

    def loop(self, plant: Robot | None = None) -> ClosedLoop:
        """The run's closed loop for the analysis (:meth:`RunConfig.loop`): its last way point."""
        from ppp_pin.theory.loop import ClosedLoop

        robot = load_arm(self.arm)
        q_d = np.asarray(self.waypoints[-1], float)  # type: ignore[index]
        moving = (
            f"time-varying reference (a joint spline until t = {self.times[-1]:g} s): the loop "
            "is analysed at its final set point; along it e'' + Kd e' + Kp e = 0"
        )
        q0 = np.asarray(self.q0, float)
        return ClosedLoop(robot, self.law(robot), q_d, q0, time_varying=moving)


def _joint(spec: ExperimentSpec, config: ArmJointInverseDynamicsConfig) -> ExperimentResult:
    robot = load_arm(config.arm)
    q0 = arm_start(robot, config)
    law = config.law(robot)
    points = np.asarray(config.waypoints, dtype=float).reshape(-1, robot.nv)
    reference = CubicSpline(times=config.times, waypoints=(tuple(q0), *map(tuple, points)))
    sim = simulate(
        robot,
        JointTracking(law=law, reference=reference),
        q0,
        settings=config,
    )
    error = sim.signals["q_d"] - sim.q
    metrics = {
        "final_error": error[-1],
        "max_abs_tracking_error": np.max(np.abs(error), axis=0),
        "rms_tracking_error": np.sqrt(np.mean(error**2, axis=0)),
    }
    return arm_result(spec, config, robot, sim, law.gains(), metrics, [], {})


@dataclass(frozen=True)
class ArmForceConfig(PlaneFields, ArmConfig):
    """§14's force control with inner position loop on the Panda, pressing on a table.

    Pose task (the orientation held by the position loop), null-space posture term as in
    :class:`ArmPoseConfig`. The table: n = (0, 0, −1) (the tool pushes down into it), rest
    z_r = 0.42 m, 2 cm below the tool's start at z = 0.44 m; K = 2000 N/m. f_d = 5 N along n.
    Gains (scalars on every component): M_d = 1, K_D = 120, K_P = 900 (inner loop
    ω_n = 30 rad/s, ζ = 2), K_F = 0.002 m/N, K_I = 0.05 m/(N s). In contact the loop's
    characteristic polynomial is M_d s³ + K_D s² + K_P (1 + K_F K) s + K_P K_I K, stable iff
    K_I < K_D (1 + K_F K)/(M_d K) = 0.30 m/(N s). Before contact x_F moves at K_I f_d =
    0.25 m/s: the gap closes within 0.2 s. At rest f_e = f_d and z_e = z_r − f_d/K = 0.4175 m.
    """

    UNITS: ClassVar[dict[str, tuple[str, str]]] = {
        "f_d": ("N", "desired force along the table's normal"),
        "Md": ("kg, kg m²", "desired inertia M_d of the inner loop (positions, angles)"),
        **FORCE_LOOP_UNITS,
        **POSTURE_UNITS,
    }

    duration: float = 2.0
    arm: str = "panda"
    stiffness: float = 2000.0
    normal: tuple[float, ...] = (0.0, 0.0, -1.0)
    rest_position: tuple[float, ...] = (0.0, 0.0, 0.42)
    f_d: float = 5.0
    Md: float = 1.0
    Kd: float = 120.0
    Kp: float = 900.0
    Kf: float = 0.002
    Ki: float = 0.05
    q_posture: tuple[float, ...] | None = PANDA_POSTURE
    K_null: float = 20.0
    D_null: float = 5.0

    def refused_overrides(self) -> dict[str, str]:
        """Force control follows no pose reference (its position loop holds x_F): nothing
        for ``min_sin_theta`` to check (the parallel law's set point has one)."""
        return {
            **super().refused_overrides(),
            "min_sin_theta": "force control follows no pose reference for it to check",
        }

    def __post_init__(self) -> None:
        super().__post_init__()
        check_scalar(self, "f_d")
        check_gains(self, "Md", "Kd", "Kp", "Kf", "Ki", size=POSE, positive=("Md",))
        self._check_posture()

    def law(self, robot: Robot, redundancy: Redundancy) -> ForceControl:
        """§14's force control on the arm's pose task (§15's for :class:`ArmParallelConfig`)."""
        return ForceControl(
            model=robot,
            Md=self.Md,
            Kd=self.Kd,
            Kp=self.Kp,
            Kf=self.Kf,
            Ki=self.Ki,
            parallel=self.PARALLEL,
            task="pose",
            redundancy=redundancy,
        )

    #: §15's parallel scheme (x_d + x_F) instead of §14's x_F alone.
    PARALLEL: ClassVar[bool] = False

    def run(self, spec: ExperimentSpec, robot: Robot | None = None) -> ExperimentResult:
        return _force(spec, self, robot)

    def loop(self, plant: Robot | None = None) -> ClosedLoop:
        """The run's closed loop for the analysis (:meth:`RunConfig.loop`): f_d along n, the
        integrator's start as the run's (bumpless: x_I(0) = x_e(0) − x_d − K_F (f_d − f_e))."""
        from ppp_pin.theory.loop import ClosedLoop

        robot, q0, redundancy = pose_setup(self, plant)
        law = self.law(robot, redundancy)
        environment = self.environment()
        f_d = np.concatenate([self.f_d * environment.n, np.zeros(3)])
        start = RobotState(robot, q0)
        h0 = np.concatenate([environment.force(start.position), np.zeros(3)])
        x_d = None
        offset = start.task_pose("pose")
        if law.parallel:
            x_d = offset if self.x_d is None else np.asarray(self.x_d, float)  # type: ignore[attr-defined]
            check_set_point(x_d, self)
            offset = -task_error(x_d, offset, "pose")
        x_I0 = offset - law.Kf @ (f_d - h0)
        return ClosedLoop(robot, law, x_d, q0, environment, f_d=f_d, x_I0=x_I0)


@dataclass(frozen=True)
class ArmParallelConfig(ArmForceConfig):
    """§15's parallel force/position control on a pose task: the position loop's reference is
    x_d + x_F, x_d a constant pose (None: the pose of q0, held). f_d along n as
    :class:`ArmForceConfig`; the bumpless start x_I(0) = x_e(0) − x_d − K_F (f_d − f_e(0)). At
    rest f_e = f_d along n, nᵀx_e = nᵀx_r + f_d / K, and across n x_e = x_d + x_F with x_F
    constant (f_d − f_e = 0 there).
    """

    UNITS: ClassVar[dict[str, tuple[str, str]]] = {
        "x_d": ("m, rad", "pose the position loop holds (null: the pose of q0)"),
    }

    x_d: tuple[float, ...] | None = None

    PARALLEL: ClassVar[bool] = True

    def __post_init__(self) -> None:
        super().__post_init__()
        check_vector(self, "x_d", POSE, optional=True)

    def refused_overrides(self) -> dict[str, str]:
        """The parallel law's pose set point is checked against ``min_sin_theta``."""
        refused = super().refused_overrides()
        refused.pop("min_sin_theta")
        return refused


def _force(
    spec: ExperimentSpec, config: ArmForceConfig, robot: Robot | None = None
) -> ExperimentResult:
    """§14 (and §15 for an :class:`ArmParallelConfig`) on the pose task."""
    robot, q0, redundancy = pose_setup(config, robot)
    environment = config.environment()
    law = config.law(robot, redundancy)
    n = environment.n
    f_d = np.concatenate([config.f_d * n, np.zeros(3)])
    x_d = None
    if law.parallel:
        x_d = task_pose(robot, q0, "pose") if config.x_d is None else config.x_d  # type: ignore[attr-defined]
        check_set_point(x_d, config)
        x_d = Constant(tuple(x_d))
    controller = ForceController(law=law, f_d=Constant(tuple(f_d)), x_d=x_d)
    sim = simulate(robot, controller, q0, environment=environment, settings=config)
    diagnostics = task_diagnostics(robot, sim.q, "pose", redundancy)
    metrics, notes = singularity_report(sim, diagnostics)
    window = settling.steady_window(len(sim.t), sim.settings.dt)
    force = sim.h_e @ n
    metrics.update(
        {
            "steady_force": float(force[window].mean()),
            "desired_force": config.f_d,
            "steady_force_error": float(config.f_d - force[window].mean()),
            # along n the position loop's held reference drops out of the force balance
            "predicted_steady_x_e_along_n": float(
                n @ force_balance(environment.rest_position, config.f_d * n, environment)
            ),
            "steady_x_e_along_n": float((sim.x[window] @ n).mean()),
            "contact_fraction": float(np.mean(force > 0.0)),
        }
    )
    metrics.update(posture_metrics(sim, redundancy))
    arrays = dict(diagnostics)
    if not law.parallel:
        arrays["phi_d"] = sim.signals["x_F"][:, 3:]
        notes.append(
            "force control: phi_d is the orientation part of x_F (the position loop's reference)"
        )
    return arm_result(spec, config, robot, sim, law.gains(), metrics, notes, arrays)



EXPERIMENTS = (
    ExperimentSpec(
        "ur5_joint_inverse_dynamics", 16, (),
        "UR5: joint-space inverse dynamics (beyond the report)",
        ArmJointInverseDynamicsConfig,
    ),
    ExperimentSpec(
        "ur5_operational_inverse_dynamics", 16, (),
        "UR5: operational inverse dynamics, ZYZ pose task (beyond the report)",
        ArmPoseConfig,
    ),
    ExperimentSpec(
        "ur5_impedance_contact", 16, (),
        "UR5: impedance control against a wall (beyond the report)",
        ArmImpedanceConfig,
    ),
    ExperimentSpec(
        "panda_operational_inverse_dynamics", 16, (),
        "Panda: operational inverse dynamics, null-space posture (beyond the report)",
        partial(
            ArmPoseConfig,
            arm="panda",
            duration=3.0,
            times=(0.0, 1.0, 2.0),
            waypoints=(
                (0.55, 0.30, 0.50, 0.50, 2.30, 1.70),
                (0.60, 0.10, 0.40, 0.10, 2.60, 2.20),
            ),
            q_posture=PANDA_POSTURE,
            K_null=20.0,
            D_null=5.0,
        ),
    ),
    ExperimentSpec(
        "panda_force_control", 16, (),
        "Panda: force control with inner position loop on a table (beyond the report)",
        ArmForceConfig,
    ),
)
