"""The pose task on an arm: the arm catalogue's start configurations, :class:`ArmConfig`
(what every pose-task configuration shares) and the pose runs' common pieces: start,
redundancy, reference, diagnostics, metrics and result (:mod:`ppp_pin.experiments.arms`
states the decisions)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, ClassVar

import numpy as np

from ppp_pin import settling
from ppp_pin.control.operational import (
    task_error,
    task_pose,
)
from ppp_pin.control.redundancy import Redundancy, TaskInverse
from ppp_pin.errors import ExperimentError, InvalidArgumentError
from ppp_pin.experiments.common import family_result
from ppp_pin.experiments.configuration import (
    JOINT_DAMPING,
    JOINT_POSITION,
    JOINT_STIFFNESS,
    ExperimentSpec,
    RunConfig,
    check_choice,
    check_gains,
    check_matrix,
    check_scalar,
    check_start,
    check_times,
    check_vector,
    is_derived,
    robot_of,
)
from ppp_pin.experiments.result import ExperimentResult, saturation_notes
from ppp_pin.robot import Robot, load_robot
from ppp_pin.robot.catalog import BuiltinRobot, builtin_robots
from ppp_pin.sim import SimulationResult
from ppp_pin.sim.environment import ElasticPlane, spring_balance
from ppp_pin.state import RobotState
from ppp_pin.trajectory import CubicSpline

if TYPE_CHECKING:
    pass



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
#: The pose task's limits (the defaults of :class:`ArmConfig`; a derived set-up's way must
#: respect them, :mod:`ppp_pin.experiments.derived`): the smallest |sin θ| of the ZYZ angles
#: a pose reference may reach, and μ_0 of the damped inverse of J_A.
MIN_SIN_THETA = 0.3
SINGULAR_THRESHOLD = 0.02
#: The units of a redundant arm's null-space posture term, declared by the pose families.
POSTURE_UNITS = {
    "q_posture": (JOINT_POSITION, "null-space posture ({joints}); null: no posture term"),
    "K_null": (JOINT_STIFFNESS, "stiffness of the null-space posture term"),
    "D_null": (JOINT_DAMPING, "damping of the null-space posture term"),
}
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
    singular_threshold: float = SINGULAR_THRESHOLD
    min_sin_theta: float = MIN_SIN_THETA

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



def _arm_robot(config: ArmConfig, robot: Robot | None = None) -> Robot:
    """The robot of a run: ``robot`` if given, a derived set-up's robot, else the arm."""
    if robot is not None or is_derived(config):
        return robot_of(config, robot)
    return load_arm(config.arm)


def arm_start(robot: Robot, config: ArmConfig) -> np.ndarray:
    """The run's start, checked (under the name it is given by: a derived set-up's
    ``q_start``, an arm experiment's ``q0``)."""
    return check_start("q_start" if is_derived(config) else "q0", config.q0, robot)


def pose_setup(
    config: ArmConfig, robot: Robot | None = None
) -> tuple[Robot, np.ndarray, Redundancy]:
    """The robot, start q0 (checked inside its joint box) and redundancy resolution of a
    pose-task run: what the runners simulate and :mod:`ppp_pin.analysis` linearises."""
    robot = _arm_robot(config, robot)
    return robot, arm_start(robot, config), recording_redundancy(config)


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


def recording_redundancy(config: ArmConfig) -> Redundancy:
    """The configuration's redundancy, recording (μ_min, δ²) as the law computes them."""
    return config.redundancy(_RecordingRedundancy)


def pose_reference(robot: Robot, config: Any, q0: np.ndarray) -> CubicSpline:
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


def singularity_report(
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


def arm_result(
    spec: ExperimentSpec,
    config: ArmConfig,
    robot: Robot,
    sim: SimulationResult,
    controller: dict[str, Any],
    metrics: dict[str, Any],
    notes: list[str],
    arrays: dict[str, np.ndarray],
) -> ExperimentResult:
    """:func:`~ppp_pin.experiments.common.family_result` with the arm's effort limits and
    gravity noted first, and the arm's ``robot_load`` (a derived set-up's its robot's)."""
    saturated = (
        f"{config.label}: torques saturated at the URDF effort limits "
        f"{np.round(sim.torque_limit, 3).tolist()} N m; gravity (0, 0, -9.81) m/s^2"
    )
    return family_result(
        spec, config, robot, sim, controller, metrics, [saturated, *notes, *saturation_notes(sim)],
        arrays=arrays, robot_load=ARMS[config.arm].load_arguments() if config.arm else None,
    )


def pose_run_outputs(
    robot: Robot, sim: SimulationResult, redundancy: Redundancy
) -> tuple[dict[str, Any], list[str], dict[str, np.ndarray]]:
    diagnostics = task_diagnostics(robot, sim.q, "pose", redundancy)
    metrics, notes = singularity_report(sim, diagnostics)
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


def posture_metrics(sim: SimulationResult, redundancy: Redundancy) -> dict[str, Any]:
    """Distance |q − q_posture| [rad] at the start and the end (empty without a posture)."""
    if redundancy.q_posture is None:
        return {}
    distance = np.linalg.norm(sim.q - redundancy.q_posture, axis=1)
    return {
        "posture_distance_start": float(distance[0]),
        "posture_distance_final": float(distance[-1]),
    }


def plane_balance(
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
