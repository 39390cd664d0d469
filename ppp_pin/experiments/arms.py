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
from ppp_pin.control.joint import JointInverseDynamics, JointTracking
from ppp_pin.control.operational import (
    OperationalInverseDynamics,
    OperationalPD,
    TaskTracking,
    task_error,
    task_pose,
)
from ppp_pin.control.redundancy import Redundancy, TaskInverse
from ppp_pin.errors import ExperimentError, InvalidArgumentError
from ppp_pin.experiments._base import (
    ACCELERATION_GAINS,
    JOINT_DAMPING,
    JOINT_POSITION,
    JOINT_STIFFNESS,
    ExperimentResult,
    ExperimentSpec,
    RunConfig,
    check_choice,
    check_gains,
    check_matrix,
    check_plane,
    check_scalar,
    check_start,
    check_times,
    check_vector,
    elastic_plane,
    is_derived,
    on_robot,
    robot_of,
    saturation_notes,
)
from ppp_pin.robot import Robot, load_robot
from ppp_pin.robot.catalog import BuiltinRobot, builtin_robots
from ppp_pin.sim import SimulationResult, simulate
from ppp_pin.sim.environment import ElasticPlane, force_balance, spring_balance
from ppp_pin.state import RobotState
from ppp_pin.trajectory import Constant, CubicSpline

if TYPE_CHECKING:
    from ppp_pin.theory.loop import ClosedLoop

__all__ = [
    "ARMS",
    "EXPERIMENTS",
    "ArmAdmittanceConfig",
    "ArmComplianceConfig",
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


#: The example-robot-data arms of the one robot catalogue (:mod:`ppp_pin.robot.catalog`).
ARMS: dict[str, BuiltinRobot] = {
    name: robot for name, robot in builtin_robots().items() if robot.example_robot_data
}

#: UR5 start: elbow up, tool axis horizontal (θ = π/2), wrist far from q5 = 0.
UR5_Q0 = (0.3, -1.3, 1.7, -0.4, 1.57, 0.0)
#: Panda start: tool tilted 0.6 rad from vertical (θ = 2.54), elbow at the side.
PANDA_Q0 = (0.3, 0.0, 0.0, -2.0, 0.0, 2.6, -0.4)
#: Each arm's start configuration [rad]: the default ``q0`` of its experiments.
START = {"ur5": UR5_Q0, "panda": PANDA_Q0}
#: Each arm's joint-space way points [rad] after q0 (``ur5_joint_inverse_dynamics``): ±0.3-0.5
#: rad on every joint, inside the joint ranges.
JOINT_WAYPOINTS = {
    "ur5": ((0.7, -1.0, 1.3, -0.8, 1.2, 0.5), (0.0, -1.5, 2.0, -0.2, 1.9, -0.4)),
    "panda": ((0.7, 0.3, 0.3, -1.6, 0.3, 3.0, 0.0), (0.0, -0.2, -0.3, -2.3, -0.3, 2.3, -0.7)),
}
#: Dimension of the pose task x = (p, φ): position [m] and ZYZ angles [rad].
POSE = 6
#: Panda posture of the null-space term: the start with the elbow swung by 0.5 rad (joints 1, 3).
PANDA_POSTURE = (-0.2, 0.0, 0.5, -2.0, 0.0, 2.6, -0.4)


def load_arm(name: str) -> Robot:
    """The UR5 (``"ur5"``) or the Panda (``"panda"``, fingers locked) as a :class:`Robot`."""
    if name not in ARMS:
        raise ExperimentError(f"unknown arm {name!r}; valid: {sorted(ARMS)}")
    return load_robot(**ARMS[name].load_arguments())


@dataclass(frozen=True)
class ArmConfig(RunConfig):
    """Shared by the arm experiments.

    Attributes:
        arm: ``"ur5"`` or ``"panda"`` (a set-up derived for a robot,
            :mod:`ppp_pin.experiments.derived`, names it ``robot`` instead; ``arm`` is then
            the arm's name if it is one of them, else ``""``).
        q0: start configuration [rad], (nv,); None (the default) takes the arm's own start,
            :data:`START` (so ``arm=panda`` alone is a valid override).
        torque_limit: None, the URDF effort limits (module docstring).
        singular_threshold: μ_0 of the damped inverse of J_A (module docstring).
        min_sin_theta: smallest |sin θ| a pose reference may reach (module docstring).
    """

    UNITS: ClassVar[dict[str, tuple[str, str]]] = {
        "arm": ("-", '"ur5" or "panda"'),
        "q0": (JOINT_POSITION, "start configuration, one value per joint ({joints})"),
        "singular_threshold": ("-", "μ_0: below μ_min = λ_min(J_A B⁻¹ J_Aᵀ) the inverse is damped"),
        "min_sin_theta": ("-", "smallest |sin θ| of the ZYZ angles a pose reference may reach"),
    }

    duration: float = 2.5
    torque_limit: float | None = None
    arm: str = "ur5"
    q0: tuple[float, ...] | None = None
    singular_threshold: float = 0.02
    min_sin_theta: float = 0.3

    HOME_NV: ClassVar[int | None] = None

    def __post_init__(self) -> None:
        if self.robot:
            self._one_start()
        super().__post_init__()
        if not is_derived(self):
            check_choice(self, "arm", sorted(ARMS))
        if self.q0 is None:
            object.__setattr__(self, "q0", START[self.arm])
        nv = self.nv
        if nv is not None:
            check_vector(self, "q0", nv)
        check_scalar(self, "singular_threshold", minimum=0.0)
        check_scalar(self, "min_sin_theta", minimum=0.0, maximum=1.0)

    @property
    def nv(self) -> int | None:
        """The arm's number of joints (its catalogue entry's); a derived set-up's robot's."""
        return super().nv if self.robot else ARMS[self.arm].nv

    @property
    def home(self) -> str:
        """The arm of the catalogue's set-up (``arm``)."""
        return self.arm

    def _one_start(self) -> None:
        """A derived set-up starts at ``q0`` = ``q_start``: the two are kept equal (an override
        of either one sets both)."""
        derived = tuple(self.setup.get("q_start", self.q_start))
        check_vector(self, "q_start", len(derived))
        check_vector(self, "q0", len(derived))
        q0, q_start = tuple(self.q0), tuple(self.q_start)  # type: ignore[arg-type]
        if q0 != q_start:
            if q0 != derived and q_start != derived:
                raise ValueError(
                    f"q_start = {list(q_start)} and q0 = {list(q0)} are two starts of one run: "
                    "give one of them (q_start)"
                )
            start = q0 if q_start == derived else q_start
            object.__setattr__(self, "q0", start)
            object.__setattr__(self, "q_start", start)

    def refused_overrides(self) -> dict[str, str]:
        """On a derived set-up the robot is chosen with ``--robot``, not ``arm``."""
        refused = super().refused_overrides()
        if self.robot:
            refused["arm"] = "the robot of a derived set-up is chosen with --robot ROBOT"
        return refused

    @property
    def label(self) -> str:
        """The robot's name in notes and messages: the arm, or the robot of a derived set-up."""
        return self.arm or getattr(self, "robot", "")

    def _check_waypoints(self, width: int) -> None:
        """``times`` strictly increasing, one waypoint of ``width`` entries per time after 0."""
        check_times(self)
        try:
            check_matrix(self, "waypoints", len(self.times) - 1, width)
        except ValueError as exc:
            raise ValueError(
                f"{exc}: one waypoint per time after the start, times = {list(self.times)}"  # type: ignore[attr-defined]
            ) from exc

    def _check_posture(self) -> None:
        """The null-space posture q_posture [rad] (or None) and its gains, nv of them; a
        posture only on a redundant arm (nv > 6), its gains only with a posture."""
        nv = self.nv
        if nv is None:
            return
        try:
            check_vector(self, "q_posture", nv, optional=True)
        except ValueError as exc:
            raise ValueError(
                f"{exc} (for arm {self.label!r}, nv = {nv}: give q_posture for that arm, or "
                "null)"
            ) from exc
        check_gains(self, "K_null", "D_null", size=nv)
        q_posture = getattr(self, "q_posture", None)
        if q_posture is not None and nv <= POSE:
            raise ValueError(
                f"q_posture: {self.label!r} has nv = {nv} joints for the pose task's m = {POSE}, "
                "no null space for a posture; leave q_posture null (and K_null, D_null 0)"
            )
        gains = [getattr(self, key, 0.0) for key in ("K_null", "D_null")]
        if q_posture is None and any(np.any(np.asarray(gain, dtype=float)) for gain in gains):
            raise ValueError(
                "K_null and D_null act on the null-space posture only: set q_posture too "
                "(a redundant arm's posture [rad]), or leave them 0"
            )

    def redundancy(self, kind: type[Redundancy] = Redundancy) -> Redundancy:
        """How the laws invert J_A (μ_0 = ``singular_threshold``) and, where the configuration
        has a ``q_posture``, the null-space posture term; ``kind`` a Redundancy class."""
        posture = getattr(self, "q_posture", None)
        return kind(
            singular_threshold=self.singular_threshold,
            q_posture=posture,
            K_null=getattr(self, "K_null", 0.0) if posture is not None else 0.0,
            D_null=getattr(self, "D_null", 0.0) if posture is not None else 0.0,
        )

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
        from ppp_pin.theory.loop import ClosedLoop

        robot = load_arm(self.arm)
        q_d = np.asarray(self.waypoints[-1], float)  # type: ignore[index]
        moving = (
            f"time-varying reference (a joint spline until t = {self.times[-1]:g} s): the loop "
            "is analysed at its final set point; along it e'' + Kd e' + Kp e = 0"
        )
        q0 = np.asarray(self.q0, float)
        return ClosedLoop(robot, self.law(robot), q_d, q0, time_varying=moving)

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
        "q_posture": (JOINT_POSITION, "null-space posture ({joints}); null: no posture term"),
        "K_null": (JOINT_STIFFNESS, "stiffness of the null-space posture term"),
        "D_null": (JOINT_DAMPING, "damping of the null-space posture term"),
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

    def law(self, robot: Robot, redundancy: Redundancy) -> OperationalPD:
        """§9's PD on the arm's pose task, the posture term (if any) from ``redundancy``."""
        return OperationalPD(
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
class ArmComplianceConfig(ArmPDConfig):
    """§11's compliance (the PD of :class:`ArmPDConfig` with g) against an elastic plane.

    At rest J_Aᵀ K_P x̃ = J_Pᵀ h_e = J_Aᵀ (h_e, 0), so K_P x̃ = (h_e, 0): the orientation
    settles on φ_d, the position along n on the springs in series,
    nᵀx_e = (k_n nᵀx_d + K nᵀx_r) / (k_n + K), k_n = nᵀ K_P,pos n (n an eigenvector of the
    position block of K_P). The defaults: the UR5's tool 5 cm up into a plane 3 cm above it.
    """

    UNITS: ClassVar[dict[str, tuple[str, str]]] = {
        "stiffness": ("N/m", "stiffness K of the elastic contact plane"),
        "normal": ("-", "unit normal n of the plane, pointing into it"),
        "rest_position": ("m", "a point x_r of the undeformed plane"),
    }

    stiffness: float = 2000.0
    normal: tuple[float, ...] = (0.0, 0.0, 1.0)
    rest_position: tuple[float, ...] = (0.0, 0.0, 0.28)

    def __post_init__(self) -> None:
        super().__post_init__()
        check_plane(self)

    def environment(self) -> ElasticPlane:
        return elastic_plane(self)

    def law(self, robot: Robot, redundancy: Redundancy) -> Compliance:
        """§11's compliance law on the arm's pose task."""
        return Compliance(
            model=robot,
            Kp=self.Kp,
            Kd=self.Kd,
            task="pose",
            gravity_compensation=self.gravity_compensation,
            null_space=redundancy if redundancy.q_posture is not None else None,
        )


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
        "q_posture": (JOINT_POSITION, "null-space posture ({joints}); null: no posture term"),
        "K_null": (JOINT_STIFFNESS, "stiffness of the null-space posture term"),
        "D_null": (JOINT_DAMPING, "damping of the null-space posture term"),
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
class ArmImpedanceConfig(ArmPoseConfig):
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
        "stiffness": ("N/m", "stiffness K of the elastic contact plane"),
        "normal": ("-", "unit normal n of the plane, pointing into it"),
        "rest_position": ("m", "a point x_r of the undeformed plane"),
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
        check_plane(self)

    def environment(self) -> ElasticPlane:
        return elastic_plane(self)

    def law(self, robot: Robot, redundancy: Redundancy) -> Impedance:
        """§12's impedance law on the arm's pose task."""
        return Impedance(
            model=robot, Md=self.Md, Kd=self.Kd, Kp=self.Kp, task="pose", redundancy=redundancy
        )

@dataclass(frozen=True)
class ArmAdmittanceConfig(ArmPoseConfig):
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
        "stiffness": ("N/m", "stiffness K of the elastic contact plane"),
        "normal": ("-", "unit normal n of the plane, pointing into it"),
        "rest_position": ("m", "a point x_r of the undeformed plane"),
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
        check_plane(self)

    def environment(self) -> ElasticPlane:
        return elastic_plane(self)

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


@dataclass(frozen=True)
class ArmForceConfig(ArmConfig):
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
        "stiffness": ("N/m", "stiffness K of the elastic contact plane"),
        "normal": ("-", "unit normal n of the plane, pointing into it"),
        "rest_position": ("m", "a point x_r of the undeformed plane"),
        "f_d": ("N", "desired force along the table's normal"),
        "Md": ("kg, kg m²", "desired inertia M_d of the inner loop (positions, angles)"),
        "Kd": ("N s/m", "damping K_D of the inner position loop (with M_d)"),
        "Kp": ("N/m", "stiffness K_P of the inner position loop (with M_d)"),
        "Kf": ("m/N", "proportional force gain K_F of C_F = K_F + K_I/s"),
        "Ki": ("m/(N s)", "integral force gain K_I of C_F"),
        "q_posture": (JOINT_POSITION, "null-space posture ({joints}); null: no posture term"),
        "K_null": (JOINT_STIFFNESS, "stiffness of the null-space posture term"),
        "D_null": (JOINT_DAMPING, "damping of the null-space posture term"),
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
        check_plane(self)
        check_scalar(self, "f_d")
        check_gains(self, "Md", "Kd", "Kp", "Kf", "Ki", size=POSE, positive=("Md",))
        self._check_posture()

    def environment(self) -> ElasticPlane:
        return elastic_plane(self)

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

# --- helpers ---------------------------------------------------------------------------------


def _arm_robot(config: ArmConfig, robot: Robot | None = None) -> Robot:
    """The robot of a run: ``robot`` if given, a derived set-up's robot, else the arm."""
    if robot is not None or is_derived(config):
        return robot_of(config, robot)
    return load_arm(config.arm)


def _q0(robot: Robot, config: ArmConfig) -> np.ndarray:
    """The run's start, checked (under the name it is given by: a derived set-up's
    ``q_start``, an arm experiment's ``q0``)."""
    return check_start("q_start" if is_derived(config) else "q0", config.q0, robot)


def pose_setup(
    config: ArmConfig, robot: Robot | None = None
) -> tuple[Robot, np.ndarray, Redundancy]:
    """The robot, start q0 (checked inside its joint box) and redundancy resolution of a
    pose-task run: what the runners simulate and :mod:`ppp_pin.analysis` linearises."""
    robot = _arm_robot(config, robot)
    return robot, _q0(robot, config), _redundancy(config)


@dataclass(frozen=True, kw_only=True, eq=False)
class _RecordingRedundancy(Redundancy):
    """A :class:`Redundancy` that keeps (μ_min, δ²) of each inverse it computes, in call order:
    one per sample of a run, as the law used them (:func:`task_diagnostics` reads them)."""

    def __post_init__(self) -> None:
        super().__post_init__()
        object.__setattr__(self, "record", [])

    def inverse(self, J_A: np.ndarray, B: np.ndarray) -> TaskInverse:
        result = super().inverse(J_A, B)
        self.record.append((result.mu_min, result.damping))  # type: ignore[attr-defined]
        return result


def _redundancy(config: ArmConfig) -> Redundancy:
    """The configuration's redundancy, recording (μ_min, δ²) as the law computes them."""
    return config.redundancy(_RecordingRedundancy)


def pose_reference(robot: Robot, config: ArmPoseConfig, q0: np.ndarray) -> CubicSpline:
    """The 6-component spline from the pose of q0; refused near the ZYZ singularity."""
    start = task_pose(robot, q0, "pose")
    points = np.asarray(config.waypoints, dtype=float).reshape(-1, 6)
    reference = CubicSpline(times=config.times, waypoints=(tuple(start), *map(tuple, points)))
    t = np.linspace(config.times[0], config.times[-1], 201)
    sin_theta = np.abs(np.sin(reference.sample(t)[0][:, 4]))
    if sin_theta.min() < config.min_sin_theta:
        raise ExperimentError(
            f"the pose reference reaches |sin theta| = {sin_theta.min():.3g} at "
            f"t = {t[np.argmin(sin_theta)]:.3g} s, below min_sin_theta = {config.min_sin_theta}: "
            "the ZYZ angles are singular at theta = 0, pi; tilt the tool away from the vertical"
        )
    return reference


def task_diagnostics(
    robot: Robot, q: np.ndarray, task: str, redundancy: Redundancy
) -> dict[str, np.ndarray]:
    """Per logged row: ``mu_min``, ``task_damping`` δ² (as the law computed them) and ``phi``.

    Both are functions of q alone (:mod:`ppp_pin.control.redundancy`), so evaluating them at
    the logged states gives what the law used at each sample; a redundancy that recorded them
    while the run went (one per logged row) is read instead.
    """
    if task != "pose":
        raise InvalidArgumentError(f"task_diagnostics is for the pose task, got {task!r}")
    q = np.asarray(q, dtype=float)
    record = getattr(redundancy, "record", None)
    state = RobotState(robot, robot.neutral())
    phi = np.empty((len(q), 3))
    mu = np.empty(len(q))
    damping = np.empty(len(q))
    recorded = record is not None and len(record) == len(q)
    for k, q_k in enumerate(q):
        state.update(q_k)
        phi[k] = state.task_pose("pose")[3:]
        if not recorded:
            inverse = Redundancy.inverse(redundancy, state.task_jacobian("pose"), state.B)
            mu[k], damping[k] = inverse.mu_min, inverse.damping
    if recorded:
        mu, damping = (np.array(column, dtype=float) for column in zip(*record))  # type: ignore[arg-type]
    return {"mu_min": mu, "task_damping": damping, "phi": phi}


def _singularity_report(
    sim: SimulationResult, diagnostics: dict[str, np.ndarray]
) -> tuple[dict[str, Any], list[str]]:
    damped = diagnostics["task_damping"] > 0.0
    sin_theta = np.abs(np.sin(diagnostics["phi"][:, 1]))
    metrics: dict[str, Any] = {
        "min_mu": float(diagnostics["mu_min"].min()),
        "damped_fraction": float(damped.mean()),
        "first_damped_time": float(sim.t[np.argmax(damped)]) if damped.any() else None,
        "min_abs_sin_theta": float(sin_theta.min()),
    }
    notes = []
    if damped.any():
        notes.append(
            f"near a kinematic singularity (mu_min down to {metrics['min_mu']:.3g}) the inverse "
            f"of J_A was damped on {100 * damped.mean():.1f}% of the samples, from "
            f"t = {metrics['first_damped_time']:.3f} s: tracking there is approximate"
        )
    return metrics, notes


def _pose_metrics(sim: SimulationResult) -> dict[str, Any]:
    position = sim.signals["x_d"] - sim.x
    return {
        "final_position_error": position[-1],
        "max_abs_position_error": np.max(np.abs(position), axis=0),
        "rms_position_error": np.sqrt(np.mean(position**2, axis=0)),
    }


def _orientation_metrics(x_d: np.ndarray, phi_d: np.ndarray, phi: np.ndarray) -> dict[str, Any]:
    error = np.array(
        [
            task_error(np.concatenate([xd, pd]), np.concatenate([xd, p]), "pose")[3:]
            for xd, pd, p in zip(x_d, phi_d, phi)
        ]
    )
    return {
        "final_orientation_error": error[-1],
        "max_abs_orientation_error": np.max(np.abs(error), axis=0),
        "rms_orientation_error": np.sqrt(np.mean(error**2, axis=0)),
    }


def _result(
    spec: ExperimentSpec,
    config: ArmConfig,
    robot: Robot,
    sim: SimulationResult,
    controller: dict[str, Any],
    metrics: dict[str, Any],
    notes: list[str],
    arrays: dict[str, np.ndarray],
) -> ExperimentResult:
    environment = sim.environment.to_dict() if sim.environment is not None else None
    derived = on_robot(config, robot) or {"robot_load": ARMS[config.arm].load_arguments()}
    return ExperimentResult(
        spec=spec,
        robot=robot.name,
        sim=sim,
        controller=controller,
        config=config,
        environment=environment,
        metrics=metrics,
        notes=tuple(
            [
                f"{config.label}: torques saturated at the URDF effort limits "
                f"{np.round(sim.torque_limit, 3).tolist()} N m; gravity (0, 0, -9.81) m/s^2",
                *notes,
                *saturation_notes(sim),
            ]
        ),
        arrays=arrays,
        **derived,
    )


def _pose_run_outputs(
    robot: Robot, sim: SimulationResult, redundancy: Redundancy
) -> tuple[dict[str, Any], list[str], dict[str, np.ndarray]]:
    diagnostics = task_diagnostics(robot, sim.q, "pose", redundancy)
    metrics, notes = _singularity_report(sim, diagnostics)
    metrics.update(_pose_metrics(sim))
    signals = sim.signals
    metrics.update(_orientation_metrics(signals["x_d"], signals["phi_d"], diagnostics["phi"]))
    return metrics, notes, diagnostics


def check_set_point(x_d: Any, config: ArmConfig) -> None:
    """Refuse a pose set point near the ZYZ singularity (|sin θ_d| < ``min_sin_theta``)."""
    sin_theta = abs(float(np.sin(np.asarray(x_d, dtype=float)[4])))
    if sin_theta < config.min_sin_theta:
        raise ExperimentError(
            f"the pose set point has |sin theta| = {sin_theta:.3g}, below min_sin_theta = "
            f"{config.min_sin_theta}: the ZYZ angles are singular at theta = 0, pi; tilt the "
            "tool away from the vertical"
        )


def _posture_metrics(sim: SimulationResult, redundancy: Redundancy) -> dict[str, Any]:
    """Distance |q − q_posture| [rad] at the start and the end (empty without a posture)."""
    if redundancy.q_posture is None:
        return {}
    distance = np.linalg.norm(sim.q - redundancy.q_posture, axis=1)
    return {
        "posture_distance_start": float(distance[0]),
        "posture_distance_final": float(distance[-1]),
    }


def _plane_balance(
    sim: SimulationResult, Kp: np.ndarray, x_d: np.ndarray, environment: ElasticPlane
) -> dict[str, Any]:
    """Predicted (:func:`~ppp_pin.environment.spring_balance` of the position block of the
    law's stiffness K_P (6, 6) toward x_d [m]) and measured rest along the plane's normal n,
    and the contact force along n [N]."""
    n = environment.n
    predicted = spring_balance(Kp[:3, :3], x_d, environment)
    window = settling.steady_window(len(sim.t), sim.settings.dt)
    return {
        "predicted_steady_x_e_along_n": float(n @ predicted),
        "steady_x_e_along_n": float((sim.x[window] @ n).mean()),
        "predicted_steady_force": float(n @ environment.force(predicted)),
        "steady_force": float((sim.h_e[window] @ n).mean()),
    }


# --- the experiments -------------------------------------------------------------------------


def _joint(spec: ExperimentSpec, config: ArmJointInverseDynamicsConfig) -> ExperimentResult:
    robot = load_arm(config.arm)
    q0 = _q0(robot, config)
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
    return _result(spec, config, robot, sim, law.gains(), metrics, [], {})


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
    metrics, notes, arrays = _pose_run_outputs(robot, sim, redundancy)
    if law.null_space is None and metrics["damped_fraction"] > 0:  # the PD inverts nothing
        notes = [
            f"near a kinematic singularity (mu_min down to {metrics['min_mu']:.3g}); the PD "
            "law does not invert J_A, task_damping is what a J_A# would have used"
        ]
    metrics.update(_posture_metrics(sim, redundancy))
    if environment is not None:
        metrics.update(_plane_balance(sim, law.Kp, np.asarray(config.x_d[:3]), environment))
    if not config.gravity_compensation:
        notes.append(
            "no gravity compensation: the rest is J_A^T Kp (x_d - x_e) = g(q), i.e. "
            "Kp (x_d - x_e) = J_A#^T g (the dynamically consistent g_A)"
            if law.null_space is None
            else "no gravity compensation: the rest is J_A^T Kp (x_d - x_e) + "
            "(I - J_A^T J_A#^T) tau_0 = g(q); with J_A# undamped there, "
            "Kp (x_d - x_e) = J_A#^T g"
        )
    return _result(spec, config, robot, sim, law.gains(), metrics, notes, arrays)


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
    metrics, notes, arrays = _pose_run_outputs(robot, sim, redundancy)
    metrics.update(_posture_metrics(sim, redundancy))
    if environment is not None:
        x_d = reference(config.times[-1])[0][:3]
        metrics.update(_plane_balance(sim, config.balance_stiffness(law), x_d, environment))
    if "x_t" in sim.signals:  # the admittance's compliant frame
        metrics["max_abs_x_t_minus_x_e"] = np.max(np.abs(sim.signals["x_t"] - sim.x), axis=0)
    return _result(spec, config, robot, sim, law.gains(), metrics, notes, arrays)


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
    metrics, notes = _singularity_report(sim, diagnostics)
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
    metrics.update(_posture_metrics(sim, redundancy))
    arrays = dict(diagnostics)
    if not law.parallel:
        arrays["phi_d"] = sim.signals["x_F"][:, 3:]
        notes.append(
            "force control: phi_d is the orientation part of x_F (the position loop's reference)"
        )
    return _result(spec, config, robot, sim, law.gains(), metrics, notes, arrays)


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
