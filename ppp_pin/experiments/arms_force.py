"""The pose-task twins of sections 14-15 on an arm: force control with inner position
loop and parallel force/position control (:mod:`ppp_pin.experiments.arms` states the
decisions)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, ClassVar

import numpy as np

from ppp_pin import settling
from ppp_pin.control.interaction import (
    ForceControl,
    ForceController,
)
from ppp_pin.control.operational import (
    task_error,
    task_pose,
)
from ppp_pin.control.redundancy import Redundancy
from ppp_pin.experiments._base import (
    ExperimentResult,
    ExperimentSpec,
    check_gains,
    check_scalar,
    check_vector,
)
from ppp_pin.experiments.common import FORCE_LOOP_UNITS, PlaneFields
from ppp_pin.robot import Robot
from ppp_pin.sim import simulate
from ppp_pin.sim.environment import force_balance
from ppp_pin.state import RobotState
from ppp_pin.trajectory import Constant

if TYPE_CHECKING:
    from ppp_pin.analysis import ClosedLoop

from ppp_pin.experiments.arm_base import (
    PANDA_POSTURE,
    POSE,
    POSTURE_UNITS,
    ArmConfig,
    arm_result,
    check_set_point,
    pose_setup,
    posture_metrics,
    singularity_report,
    task_diagnostics,
)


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
        from ppp_pin.analysis import ClosedLoop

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
