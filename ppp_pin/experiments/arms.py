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

from ppp_pin.control.joint import JointInverseDynamics, JointTracking
from ppp_pin.experiments._base import (
    ACCELERATION_GAINS,
    JOINT_POSITION,
    ExperimentResult,
    ExperimentSpec,
    check_gains,
)
from ppp_pin.experiments.arm_base import (
    ARMS,
    JOINT_WAYPOINTS,
    PANDA_POSTURE,
    START,
    ArmConfig,
    arm_result,
    arm_start,
    check_set_point,
    load_arm,
    pose_reference,
    pose_setup,
)
from ppp_pin.experiments.arms_force import ArmForceConfig, ArmParallelConfig
from ppp_pin.experiments.arms_pose import (
    ArmAdmittanceConfig,
    ArmComplianceConfig,
    ArmImpedanceConfig,
    ArmPDConfig,
    ArmPoseConfig,
)
from ppp_pin.robot import Robot
from ppp_pin.sim import simulate
from ppp_pin.trajectory import CubicSpline

if TYPE_CHECKING:
    from ppp_pin.analysis import ClosedLoop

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
        return _joint(spec, self)

    def loop(self, plant: Robot | None = None) -> ClosedLoop:
        """The run's closed loop for the analysis (:meth:`RunConfig.loop`): its last way point."""
        from ppp_pin.analysis import ClosedLoop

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
