"""The pose-task twins of sections 9-13 on an arm: PD and compliance to a set point,
operational inverse dynamics, impedance and admittance along a pose spline
(:mod:`ppp_pin.experiments.arms` states the decisions)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, ClassVar

import numpy as np

from ppp_pin.control.interaction import (
    Admittance,
    AdmittanceController,
    Compliance,
    Impedance,
)
from ppp_pin.control.operational import (
    OperationalInverseDynamics,
    OperationalPD,
    TaskTracking,
)
from ppp_pin.control.redundancy import Redundancy
from ppp_pin.experiments.common import PlaneFields
from ppp_pin.experiments.configuration import (
    ACCELERATION_GAINS,
    ExperimentSpec,
    check_choice,
    check_gains,
    check_vector,
)
from ppp_pin.experiments.result import ExperimentResult
from ppp_pin.robot import Robot
from ppp_pin.sim import simulate
from ppp_pin.sim.environment import ElasticPlane
from ppp_pin.trajectory import Constant, CubicSpline

if TYPE_CHECKING:
    from ppp_pin.theory.loop import ClosedLoop

from ppp_pin.experiments.arm_base import (
    POSE,
    POSTURE_UNITS,
    ArmConfig,
    arm_result,
    check_set_point,
    plane_balance,
    pose_reference,
    pose_run_outputs,
    pose_setup,
    posture_metrics,
)


@dataclass(frozen=True)
class ArmPDConfig(ArmConfig):
    """§9's PD on a pose task x = (p, φ) to a set point x_d (position [m], ZYZ angles [rad]).

    τ = g + J_Aᵀ (K_P x̃ − K_D J_A q̇) [+ (I − J_Aᵀ J_A^{#T}) τ_0 with a ``q_posture``]: the
    orientation part is a PD on the ZYZ error φ_d − φ_e (wrapped). K_P [N/m on positions,
    N m/rad on angles], K_D [N s/m, N m s/rad]: a scalar, six diagonal entries or a 6 x 6
    matrix. With ``gravity_compensation`` the rest is x_e = x_d; without it
    J_Aᵀ K_P x̃ = g(q), i.e. K_P x̃ = J_A^{#T} g. The defaults: the UR5 tool 5 cm up from
    its start, orientation held (``operational_pd_*`` on an arm derive their own,
    :mod:`ppp_pin.experiments.derived`).
    """

    UNITS: ClassVar[dict[str, tuple[str, str]]] = {
        "x_d": ("m, rad", "desired pose (x, y, z [m], ZYZ angles φ, θ, ψ [rad])"),
        "Kp": ("N/m, N m/rad", "stiffness K_P (positions, angles)"),
        "Kd": ("N s/m, N m s/rad", "damping K_D (positions, angles)"),
        "gravity_compensation": ("-", "true: the law adds g(q)"),
        **POSTURE_UNITS,
    }

    duration: float = 2.0
    x_d: tuple[float, ...] = (0.50, 0.269, 0.30, 0.30, 1.5708, 1.5708)
    Kp: Any = (400.0, 400.0, 400.0, 20.0, 20.0, 20.0)
    Kd: Any = (80.0, 80.0, 80.0, 4.0, 4.0, 4.0)
    gravity_compensation: bool = True
    q_posture: tuple[float, ...] | None = None
    K_null: float = 0.0
    D_null: float = 0.0

    def __post_init__(self) -> None:
        super().__post_init__()
        check_vector(self, "x_d", POSE)
        check_gains(self, "Kp", "Kd", size=POSE)
        check_choice(self, "gravity_compensation", (True, False))
        self._check_posture()

    #: The law: §9's PD (§11's compliance for :class:`ArmComplianceConfig`), same arguments.
    LAW: ClassVar[type[OperationalPD]] = OperationalPD

    def law(self, robot: Robot, redundancy: Redundancy) -> OperationalPD:
        """§9's PD (:attr:`LAW`) on the arm's pose task, the posture term (if any) from
        ``redundancy``."""
        return self.LAW(
            model=robot,
            Kp=self.Kp,
            Kd=self.Kd,
            gravity_compensation=self.gravity_compensation,
            task="pose",
            null_space=redundancy if redundancy.q_posture is not None else None,
        )

    def environment(self) -> ElasticPlane | None:
        """No environment (the compliance configuration's plane)."""
        return None

    def run(self, spec: ExperimentSpec, robot: Robot | None = None) -> ExperimentResult:
        return _pd(spec, self, robot)

    def loop(self, plant: Robot | None = None) -> ClosedLoop:
        """The run's closed loop for the analysis (:meth:`RunConfig.loop`): the same robot, start,
        law (with the run's redundancy) and environment; the constant set point refused as
        the run refuses it."""
        from ppp_pin.theory.loop import ClosedLoop

        robot, q0, redundancy = pose_setup(self, plant)
        law = self.law(robot, redundancy)
        check_set_point(self.x_d, self)
        return ClosedLoop(robot, law, np.asarray(self.x_d, float), q0, self.environment())


@dataclass(frozen=True)
class ArmComplianceConfig(PlaneFields, ArmPDConfig):
    """§11's compliance (the PD of :class:`ArmPDConfig` with g) against an elastic plane.

    At rest J_Aᵀ K_P x̃ = J_Pᵀ h_e = J_Aᵀ (h_e, 0), so K_P x̃ = (h_e, 0): the orientation
    settles on φ_d, the position along n on the springs in series,
    nᵀx_e = (k_n nᵀx_d + K nᵀx_r) / (k_n + K), k_n = nᵀ K_P,pos n (n an eigenvector of the
    position block of K_P). The defaults: the UR5's tool 5 cm up into a plane 3 cm above it.
    """

    stiffness: float = 2000.0
    normal: tuple[float, ...] = (0.0, 0.0, 1.0)
    rest_position: tuple[float, ...] = (0.0, 0.0, 0.28)

    LAW: ClassVar[type[OperationalPD]] = Compliance


@dataclass(frozen=True)
class ArmPoseConfig(ArmConfig):
    """Operational inverse dynamics (§10's law) on a pose task x = (p, φ).

    The reference is a cubic spline per component (3 positions [m], 3 ZYZ angles [rad])
    from the pose of q0 through ``waypoints`` at ``times``, continuous accelerations, zero end
    velocities. Gains K_P = 400 1/s², K_D = 40 1/s on all six components (critically damped
    at 20 rad/s).

    UR5 default: from p = (0.500, 0.269, 0.251) m, φ = (0.30, π/2, π/2) to
    (0.40, 0.37, 0.40) m, (0.60, 1.20, 1.90) rad at 1 s and (0.55, 0.17, 0.30) m,
    (0.10, 1.80, 1.30) rad at 2 s: θ stays in [1.2, 1.8], |sin θ| ≥ 0.93.

    Panda (``panda_operational_inverse_dynamics``): the null-space posture term pulls the
    self-motion toward ``q_posture`` with K_null [N m/rad] and D_null [N m s/rad]; None gives
    no posture term (``q_posture=None`` with the other two 0).
    """

    UNITS: ClassVar[dict[str, tuple[str, str]]] = {
        "times": ("s", "instants of the waypoints, strictly increasing"),
        "waypoints": ("m, rad", "pose waypoints (x, y, z [m], φ, θ, ψ [rad]) at `times`"),
        **ACCELERATION_GAINS,
        **POSTURE_UNITS,
    }

    times: tuple[float, ...] = (0.0, 1.0, 2.0)
    waypoints: tuple[tuple[float, ...], ...] = (
        (0.40, 0.37, 0.40, 0.60, 1.20, 1.90),
        (0.55, 0.17, 0.30, 0.10, 1.80, 1.30),
    )
    Kp: float = 400.0
    Kd: float = 40.0
    q_posture: tuple[float, ...] | None = None
    K_null: float = 0.0
    D_null: float = 0.0

    def __post_init__(self) -> None:
        super().__post_init__()
        self._check_waypoints(POSE)
        check_gains(self, "Kp", "Kd", size=POSE)
        self._check_posture()

    def law(self, robot: Robot, redundancy: Redundancy) -> OperationalInverseDynamics:
        """§10's law on the arm's pose task, J_A inverted as ``redundancy`` says."""
        return OperationalInverseDynamics(
            model=robot, Kp=self.Kp, Kd=self.Kd, task="pose", redundancy=redundancy
        )

    def environment(self) -> ElasticPlane | None:
        """No environment (the impedance and admittance configurations' plane)."""
        return None

    def controller(self, law: Any, reference: CubicSpline) -> Any:
        """The controller that runs ``law`` along ``reference``: the task tracking."""
        return TaskTracking(law=law, reference=reference)

    def balance_stiffness(self, law: Any) -> np.ndarray:
        """The stiffness of the spring balance against the plane: the law's K_P."""
        return law.Kp

    def run(self, spec: ExperimentSpec, robot: Robot | None = None) -> ExperimentResult:
        return _operational(spec, self, robot)

    def loop(self, plant: Robot | None = None) -> ClosedLoop:
        """The run's closed loop for the analysis (:meth:`RunConfig.loop`): at the pose spline's
        end (checked as the run checks it)."""
        from ppp_pin.theory.loop import ClosedLoop

        robot, q0, redundancy = pose_setup(self, plant)
        law = self.law(robot, redundancy)
        pose_reference(robot, self, q0)  # the run's check of the spline
        x_d = np.asarray(self.waypoints[-1], float)
        moving = (
            f"time-varying reference (a pose spline until t = {self.times[-1]:g} s): the loop "
            "is analysed at its final set point"
        )
        return ClosedLoop(robot, law, x_d, q0, self.environment(), time_varying=moving)

@dataclass(frozen=True)
class ArmImpedanceConfig(PlaneFields, ArmPoseConfig):
    """§12's impedance law on the UR5 pose task, pushing into a vertical wall.

    The wall: normal n = (1, 0, 0) (pointing into it, the tool's horizontal axis points at
    it), rest x_r = 0.55 m, stiffness K = 2000 N/m. The reference moves the tool centre from
    x = 0.50 m to x_d = 0.60 m (5 cm beyond the wall) and up 5 cm in 1.5 s, orientation held,
    then holds. Impedance M_d = 1 (kg, kg m² on angles), K_D = 40, K_P = 400 per component:
    free, ω_n = 20 rad/s, ζ = 1; in contact along n, K_P + K = 2400 N/m, ζ = 0.41 (settles
    within 0.3 s). Balance along n: K_P (x_d − x_e) = K (x_e − x_r), x_e = (K_P x_d + K x_r) /
    (K_P + K) = 0.5583 m, f_e = 16.7 N.
    """

    UNITS: ClassVar[dict[str, tuple[str, str]]] = {
        "Kp": ("N/m, N m/rad", "desired stiffness K_P (positions, angles)"),
        "Kd": ("N s/m, N m s/rad", "desired damping K_D (positions, angles)"),
        "Md": ("kg, kg m²", "desired inertia M_d (positions, angles)"),
    }

    duration: float = 2.5
    times: tuple[float, ...] = (0.0, 1.5)
    waypoints: tuple[tuple[float, ...], ...] = ((0.60, 0.269, 0.30, 0.30, 1.5708, 1.5708),)
    Md: float = 1.0
    Kd: float = 40.0
    Kp: float = 400.0
    stiffness: float = 2000.0
    normal: tuple[float, ...] = (1.0, 0.0, 0.0)
    rest_position: tuple[float, ...] = (0.55, 0.0, 0.0)

    def __post_init__(self) -> None:
        super().__post_init__()
        check_gains(self, "Md", size=POSE, positive=("Md",))

    def law(self, robot: Robot, redundancy: Redundancy) -> Impedance:
        """§12's impedance law on the arm's pose task."""
        return Impedance(
            model=robot, Md=self.Md, Kd=self.Kd, Kp=self.Kp, task="pose", redundancy=redundancy
        )

@dataclass(frozen=True)
class ArmAdmittanceConfig(PlaneFields, ArmPoseConfig):
    """§13's admittance on a pose task: a compliant frame Σ_t (M_t, K_Dt, K_Pt on all six
    components, driven by h_A = (h_e, 0)) tracked by an inner motion loop (K_P [1/s²],
    K_D [1/s]). At rest x_t = x_e and, along n, x_e = (k_n x_d + K x_r)/(k_n + K) with
    k_n = nᵀ K_Pt,pos n. Defaults: :class:`ArmImpedanceConfig`'s wall and reference, the inner
    loop critically damped at 50 rad/s.
    """

    UNITS: ClassVar[dict[str, tuple[str, str]]] = {
        "Kp": ("1/s²", "proportional gain K_P of the inner motion loop"),
        "Kd": ("1/s", "derivative gain K_D of the inner motion loop"),
        "Mt": ("kg, kg m²", "inertia M_t of the compliant frame (positions, angles)"),
        "Kdt": ("N s/m, N m s/rad", "damping K_Dt of the compliant frame (positions, angles)"),
        "Kpt": ("N/m, N m/rad", "stiffness K_Pt of the compliant frame (positions, angles)"),
    }

    duration: float = 2.5
    times: tuple[float, ...] = (0.0, 1.5)
    waypoints: tuple[tuple[float, ...], ...] = ((0.60, 0.269, 0.30, 0.30, 1.5708, 1.5708),)
    Mt: Any = 1.0
    Kdt: Any = 40.0
    Kpt: Any = 400.0
    Kp: Any = 2500.0
    Kd: Any = 100.0
    stiffness: float = 2000.0
    normal: tuple[float, ...] = (1.0, 0.0, 0.0)
    rest_position: tuple[float, ...] = (0.55, 0.0, 0.0)

    def __post_init__(self) -> None:
        super().__post_init__()
        check_gains(self, "Mt", "Kdt", "Kpt", size=POSE, positive=("Mt",))

    def law(self, robot: Robot, redundancy: Redundancy) -> Admittance:
        """§13's admittance law on the arm's pose task."""
        return Admittance(
            model=robot,
            Mt=self.Mt,
            Kdt=self.Kdt,
            Kpt=self.Kpt,
            Kp=self.Kp,
            Kd=self.Kd,
            task="pose",
            redundancy=redundancy,
        )

    def controller(self, law: Any, reference: CubicSpline) -> Any:
        """The admittance controller: the compliant frame's state along ``reference``."""
        return AdmittanceController(law=law, reference=reference)

    def balance_stiffness(self, law: Any) -> np.ndarray:
        """The compliant frame's K_Pt: it balances the plane."""
        return law.Kpt


def _pd(
    spec: ExperimentSpec, config: ArmPDConfig, robot: Robot | None = None
) -> ExperimentResult:
    """§9 (and §11 for an :class:`ArmComplianceConfig`) on the pose task."""
    robot, q0, redundancy = pose_setup(config, robot)
    law = config.law(robot, redundancy)
    check_set_point(config.x_d, config)
    environment = config.environment()
    controller = TaskTracking(law=law, reference=Constant(config.x_d))
    sim = simulate(robot, controller, q0, environment=environment, settings=config)
    metrics, notes, arrays = pose_run_outputs(robot, sim, redundancy)
    if law.null_space is None and metrics["damped_fraction"] > 0:  # the PD inverts nothing
        notes = [
            f"near a kinematic singularity (mu_min down to {metrics['min_mu']:.3g}); the PD "
            "law does not invert J_A, task_damping is what a J_A# would have used"
        ]
    metrics.update(posture_metrics(sim, redundancy))
    if environment is not None:
        metrics.update(plane_balance(sim, law.Kp, np.asarray(config.x_d[:3]), environment))
    if not config.gravity_compensation:
        notes.append(
            "no gravity compensation: the rest is J_A^T Kp (x_d - x_e) = g(q), i.e. "
            "Kp (x_d - x_e) = J_A#^T g (the dynamically consistent g_A)"
            if law.null_space is None
            else "no gravity compensation: the rest is J_A^T Kp (x_d - x_e) + "
            "(I - J_A^T J_A#^T) tau_0 = g(q); with J_A# undamped there, "
            "Kp (x_d - x_e) = J_A#^T g"
        )
    return arm_result(spec, config, robot, sim, law.gains(), metrics, notes, arrays)


def _operational(
    spec: ExperimentSpec, config: ArmPoseConfig, robot: Robot | None = None
) -> ExperimentResult:
    """§10 (and §12, §13 for the impedance and admittance configurations) on the pose task."""
    robot, q0, redundancy = pose_setup(config, robot)
    environment = config.environment()
    law = config.law(robot, redundancy)
    reference = pose_reference(robot, config, q0)
    controller = config.controller(law, reference)
    sim = simulate(robot, controller, q0, environment=environment, settings=config)
    metrics, notes, arrays = pose_run_outputs(robot, sim, redundancy)
    metrics.update(posture_metrics(sim, redundancy))
    if environment is not None:
        x_d = reference(config.times[-1])[0][:3]
        metrics.update(plane_balance(sim, config.balance_stiffness(law), x_d, environment))
    if "x_t" in sim.signals:  # the admittance's compliant frame
        metrics["max_abs_x_t_minus_x_e"] = np.max(np.abs(sim.signals["x_t"] - sim.x), axis=0)
    return arm_result(spec, config, robot, sim, law.gains(), metrics, notes, arrays)
