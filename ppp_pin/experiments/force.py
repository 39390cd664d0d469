"""Report sections 14-15: force control with inner position loop and parallel force/position
control (:mod:`ppp_pin.experiments.interaction` states the environment and start)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, ClassVar

import numpy as np

from ppp_pin import settling
from ppp_pin.control.interaction import (
    ForceControl,
    ForceController,
)
from ppp_pin.experiments import derived, derived_task
from ppp_pin.experiments.arms import (
    ArmForceConfig,
    ArmParallelConfig,
)
from ppp_pin.experiments.common import FORCE_LOOP_UNITS, family_result
from ppp_pin.experiments.configuration import (
    ExperimentSpec,
    RunConfig,
    check_gains,
    check_scalar,
    check_vector,
    final_set_point,
    robot_of,
)
from ppp_pin.experiments.operational import (
    TASK,
    start_configuration,
    tracking_metrics,
)
from ppp_pin.experiments.result import ExperimentResult
from ppp_pin.robot import Robot
from ppp_pin.sim import simulate
from ppp_pin.sim.environment import force_balance
from ppp_pin.state import RobotState
from ppp_pin.trajectory import Constant, CubicSpline, Trajectory

if TYPE_CHECKING:
    from ppp_pin.theory.loop import ClosedLoop
from ppp_pin.experiments.contact import ContactConfig, contact_metrics, contact_notes, task_plane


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
        **FORCE_LOOP_UNITS,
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

        def position(task: derived_task.TaskDerivation) -> dict[str, Any]:
            plane = task_plane(task, free=False)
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

        def pose(pose: derived_task.PoseDerivation) -> dict[str, Any]:
            plane = derived_task.pose_plane(pose, free=False)
            stiffness, step = plane["stiffness"], pose.step
            Kf = 5.0 / stiffness
            Kd = 2 * 2.0 * 3 * derived_task.ARM_OMEGA  # per unit of M_d: ζ = 2 at 3 ω
            force = {
                **derived_task.posture_fields(pose),
                **plane,
                "rest_position": derived.vector(pose.x_0[:3] + 0.5 * step),
                "f_d": 0.05 * float(pose.Kp[0]) * float(np.linalg.norm(step)),
                "Md": derived.vector(pose.mass),
                "Kp": derived.vector(pose.mass * (3 * derived_task.ARM_OMEGA) ** 2),
                "Kd": derived.vector(pose.mass * Kd),
                "Kf": Kf,
                "Ki": Kd * (1 + Kf * stiffness) / stiffness / 7.0,
                "duration": 2.0,
            }
            if parallel:
                force["x_d"] = derived.vector(pose.x_0)
            return force

        family = ArmParallelConfig if parallel else ArmForceConfig
        return derived_task.task_family(robot, joint, setup, position, family, pose)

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
        **contact_metrics(sim, predicted),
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
    notes = contact_notes(robot, config, sim, checked, notes)
    return family_result(spec, config, robot, sim, law.gains(), metrics, notes, arrays=arrays)
