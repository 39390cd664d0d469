"""The task part of the derived set-ups (:mod:`ppp_pin.experiments.derived` states the rule):
the position task on a 3-DoF robot, the pose task on an arm, and the fields the
operational families' rules share."""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from ppp_pin.errors import ExperimentError
from ppp_pin.experiments.arm_base import ARMS, MIN_SIN_THETA, SINGULAR_THRESHOLD
from ppp_pin.experiments.configuration import RunConfig
from ppp_pin.experiments.derived import EFFORT_FRACTION, OMEGA, ZETA, Derivation, vector
from ppp_pin.robot import Robot
from ppp_pin.rotations import wrap_angles
from ppp_pin.state import RobotState

__all__ = [
    "PoseDerivation",
    "TaskDerivation",
    "derive_pose",
    "derive_task",
    "task_family",
]

MIN_SIGMA = 0.02
#: Null-space posture gains of a redundant arm [N m/rad, N m s/rad] (the Panda experiments').
K_NULL = 20.0
D_NULL = 5.0
#: Each shortening of the pose step until the PD's initial demand fits the efforts.
STEP_SHRINK = 0.8
#: The pose task's bandwidth on an arm [rad/s]: half of OMEGA (the wrists' efforts are small).
ARM_OMEGA = 5.0
#: The no-gravity variant's stiffening on an arm is at most this (stiffer loops chatter at
#: the effort limits with the 1 ms step).
MAX_STIFFENING = 3.0


# --- the task space (§9-15) ------------------------------------------------------------------


@dataclass(frozen=True)
class TaskDerivation:
    """The operational part of the rule: targets, apparent inertia bound, gains, the plane."""

    x_0: np.ndarray
    x_mid: np.ndarray
    x_d: np.ndarray
    sigma_min: float
    lambda_max: float
    g_A_max: float
    Kp: float
    Kd: float
    settle: float
    Kp_no_gravity: float
    Kd_no_gravity: float

    @property
    def step(self) -> np.ndarray:
        return self.x_d - self.x_0

    @property
    def normal(self) -> np.ndarray:
        return self.step / np.linalg.norm(self.step)

    def to_dict(self) -> dict[str, Any]:
        return {
            "x_0": self.x_0.tolist(),
            "x_d": self.x_d.tolist(),
            "x_mid": self.x_mid.tolist(),
            "sigma_min_J_P": self.sigma_min,
            "lambda_max_B_A": self.lambda_max,
            "g_A_max": self.g_A_max,
            "task_Kp": self.Kp,
            "task_Kd": self.Kd,
            "settle_time": self.settle,
            "task_Kp_no_gravity": self.Kp_no_gravity,
            "task_Kd_no_gravity": self.Kd_no_gravity,
            "normal": self.normal.tolist(),
        }


#: The least end-effector travel [m] between the derived start and target of a task family.
MIN_TRAVEL = 1e-4


def _check_moves(joint: Derivation, step: np.ndarray) -> None:
    """Refuse a derived step that hardly moves the end-effector point: the task gains, the
    plane's normal n = Δx / |Δx| and the force set-ups are all scaled by |Δx|."""
    travel = float(np.linalg.norm(step))
    if not travel >= MIN_TRAVEL:
        raise ExperimentError(
            f"robot {joint.robot!r}: the derived start and target of the operational families "
            f"move the end effector by {travel:.3g} m (< {MIN_TRAVEL} m): the joints of the step "
            "do not move its point; give the end effector an offset from the last joint axis "
            "(the card's [ee] row, or --ee FRAME)"
        )


def derive_task(robot: Robot, joint: Derivation) -> TaskDerivation:
    """The task-space part of the rule (module docstring).

    Raises:
        ExperimentError: the robot is not a 3-DoF robot (the position task needs m = nv = 3),
            or J_P is near-singular between the start and the target.
    """
    if robot.nv != 3:
        raise ExperimentError(
            f"the operational-space families (sections 9-15) need the position task with "
            f"m = nv = 3 or the pose task with nv >= 6, and robot {joint.robot!r} has "
            f"nv = {robot.nv}; robots that fit: a 3-DoF serial robot (built-ins ppp, rrp, rpr, "
            "or your own card) or an arm of 6 or more joints (ur5, panda)"
        )
    state = RobotState(robot, joint.q_start)
    sigma, lambda_max, g_A_max = np.inf, 0.0, 0.0
    for s in np.linspace(0.0, 1.0, 21):
        state.update(joint.q_start + s * joint.delta)
        J = state.J_P
        sigma = min(sigma, float(np.linalg.svd(J, compute_uv=False)[-1]))
        if sigma < MIN_SIGMA:
            raise ExperimentError(
                f"robot {joint.robot!r}: the position Jacobian is near-singular between the "
                f"derived start and target (sigma_min = {sigma:.3g} m < {MIN_SIGMA}); the "
                "operational families need a non-singular J_P there"
            )
        B_A = np.linalg.inv(J @ np.linalg.solve(state.B, J.T))
        lambda_max = max(lambda_max, float(np.linalg.eigvalsh(0.5 * (B_A + B_A.T))[-1]))
        g_A_max = max(g_A_max, float(np.linalg.norm(np.linalg.solve(J.T, state.g))))
    x = []
    for q in (joint.q_start, joint.q_start + 0.5 * joint.delta, joint.q_target):
        state.update(q)
        x.append(np.array(state.task_pose("position"), dtype=float))
    step = x[2] - x[0]
    _check_moves(joint, step)
    state.update(joint.q_start)
    push = np.abs(state.J_P.T @ step)
    room = EFFORT_FRACTION * (joint.effort - joint.g_max)
    with np.errstate(divide="ignore"):
        Kp_effort = float(np.min(np.where(push > 0, room / push, np.inf)))
    Kp = min(max(lambda_max * OMEGA**2, g_A_max / (0.25 * np.linalg.norm(step))), Kp_effort)
    omega = math.sqrt(Kp / lambda_max)
    Kp_sag = max(Kp, g_A_max / (0.25 * np.linalg.norm(step)))
    return TaskDerivation(
        Kp_no_gravity=Kp_sag,
        Kd_no_gravity=2 * ZETA * math.sqrt(Kp_sag * lambda_max),
        settle=float(np.clip(round(20.0 / omega, 1), 3.0, 15.0)),
        x_0=x[0],
        x_mid=x[1],
        x_d=x[2],
        sigma_min=sigma,
        lambda_max=lambda_max,
        g_A_max=g_A_max,
        Kp=Kp,
        Kd=2 * ZETA * math.sqrt(Kp * lambda_max),
    )


# --- the pose task on an arm (§9-15, nv >= 6) ---------------------------------------------


@dataclass(frozen=True)
class PoseDerivation:
    """The pose-task part of the rule on an arm (module docstring): targets, inertia bounds,
    gains (six diagonal entries: three positions, three ZYZ angles), the step fraction κ."""

    scale: float
    q_target: np.ndarray
    x_0: np.ndarray
    x_mid: np.ndarray
    x_d: np.ndarray
    min_sin_theta: float
    min_mu: float
    lambda_position: float
    lambda_orientation: float
    Kp: np.ndarray
    Kd: np.ndarray
    demand: np.ndarray
    sag_bound: tuple[float, float]
    q_posture: np.ndarray | None

    @property
    def step(self) -> np.ndarray:
        """x_d − x_0 of the position part [m], (3,)."""
        return self.x_d[:3] - self.x_0[:3]

    @property
    def normal(self) -> np.ndarray:
        return self.step / np.linalg.norm(self.step)

    @property
    def stiffening(self) -> float:
        """c >= 1 of the no-gravity variant: c K_P keeps the sag bound within a quarter of the
        step, |g_A,pos| / (c k_P) <= |Δx_P| / 4 and |g_A,ori| / (c k_O) <= |Δφ| / 4 (a part
        of the step that is zero asks nothing)."""
        angles = float(np.linalg.norm(self.x_d[3:] - self.x_0[3:]))
        length = float(np.linalg.norm(self.step))
        need = max(
            self.sag_bound[0] / (0.25 * length) if length > 0 else 1.0,
            self.sag_bound[1] / (0.25 * angles) if angles > 0 else 1.0,
        )
        return float(np.clip(need, 1.0, MAX_STIFFENING))

    @property
    def mass(self) -> np.ndarray:
        """diag(λ_P, λ_P, λ_P, λ_O, λ_O, λ_O) [kg, kg m²], (6,)."""
        return np.repeat([self.lambda_position, self.lambda_orientation], 3)

    def to_dict(self) -> dict[str, Any]:
        return {
            "task": "pose",
            "step_fraction": self.scale,
            "q_target_task": self.q_target.tolist(),
            "x_0": self.x_0.tolist(),
            "x_mid": self.x_mid.tolist(),
            "x_d": self.x_d.tolist(),
            "min_abs_sin_theta": self.min_sin_theta,
            "min_mu": self.min_mu,
            "lambda_max_B_A_position": self.lambda_position,
            "lambda_max_B_A_orientation": self.lambda_orientation,
            "task_Kp": self.Kp.tolist(),
            "task_Kd": self.Kd.tolist(),
            "initial_pd_demand": self.demand.tolist(),
            "no_gravity_sag_bound": list(self.sag_bound),
            "no_gravity_stiffening": self.stiffening,
            "settle_time": 20.0 / ARM_OMEGA,
            "normal": self.normal.tolist(),
            "q_posture": None if self.q_posture is None else self.q_posture.tolist(),
        }


def derive_pose(robot: Robot, joint: Derivation) -> PoseDerivation:
    """The pose-task part of the rule (module docstring) on an arm (nv >= 6).

    Raises:
        ExperimentError: the joint segment q_s → q_s + Δ comes near the ZYZ singularity
            (|sin θ| < 0.3) or a kinematic one (μ_min < 0.02), or no step fraction κ ≥ 0.01
            keeps the PD's initial demand within the effort room.
    """
    state = RobotState(robot, joint.q_start)
    sin_theta, mu, lam_P, lam_O = np.inf, np.inf, 0.0, 0.0
    sag_P, sag_O = 0.0, 0.0
    for s in np.linspace(0.0, 1.0, 21):
        q = joint.q_start + s * joint.delta
        state.update(q)
        J = state.task_jacobian("pose")
        Lambda_inv = J @ np.linalg.solve(state.B, J.T)
        Lambda_inv = 0.5 * (Lambda_inv + Lambda_inv.T)
        sin_theta = min(sin_theta, abs(float(np.sin(state.task_pose("pose")[4]))))
        mu = min(mu, float(np.linalg.eigvalsh(Lambda_inv)[0]))
        where = f"between the derived start and target of robot {joint.robot!r} (at s = {s:.2f})"
        if sin_theta < MIN_SIN_THETA:
            raise ExperimentError(
                f"the tool comes near the ZYZ singularity {where}: |sin theta| = "
                f"{sin_theta:.3g} < {MIN_SIN_THETA}; the pose-task families need the tool "
                "axis away from the vertical on the way"
            )
        if mu < SINGULAR_THRESHOLD:
            raise ExperimentError(
                f"the arm comes near a kinematic singularity {where}: mu_min = {mu:.3g} < "
                f"{SINGULAR_THRESHOLD} (smallest eigenvalue of J_A B^-1 J_A^T); the pose-task "
                "families need an undamped, exact J_A# on the way"
            )
        B_A = np.linalg.inv(Lambda_inv)
        lam_P = max(lam_P, float(np.linalg.eigvalsh(B_A[:3, :3])[-1]))
        lam_O = max(lam_O, float(np.linalg.eigvalsh(B_A[3:, 3:])[-1]))
        g_A = np.linalg.solve(Lambda_inv, J @ np.linalg.solve(state.B, state.g))  # J_A#ᵀ g
        sag_P, sag_O = max(sag_P, np.linalg.norm(g_A[:3])), max(sag_O, np.linalg.norm(g_A[3:]))
    k = np.repeat([lam_P, lam_O], 3) * ARM_OMEGA**2
    Kd = 2 * ZETA * np.sqrt(k * np.repeat([lam_P, lam_O], 3))
    state.update(joint.q_start)
    x_0 = state.task_pose("pose")
    J_0 = state.task_jacobian("pose")
    room = EFFORT_FRACTION * (joint.effort - joint.g_max)
    scale = 1.0
    while True:
        state.update(joint.q_start + scale * joint.delta)
        error = wrap_angles(state.task_pose("pose") - x_0)
        demand = np.abs(J_0.T @ (k * error))
        if np.all(demand <= room):
            break
        scale *= STEP_SHRINK
        if scale < 0.01:
            raise ExperimentError(
                f"robot {joint.robot!r}: even 1 % of the derived joint step asks the pose PD "
                f"for more than the effort room 0.6 (tau_max - g) = {np.round(room, 3).tolist()}"
            )
    x_d = x_0 + error  # angles continuous from x_0 (the spline's way points)
    _check_moves(joint, error[:3])
    state.update(joint.q_start + 0.5 * scale * joint.delta)
    x_mid = x_0 + wrap_angles(state.task_pose("pose") - x_0)
    return PoseDerivation(
        scale=scale,
        q_target=joint.q_start + scale * joint.delta,
        x_0=x_0,
        x_mid=x_mid,
        x_d=x_d,
        min_sin_theta=sin_theta,
        min_mu=mu,
        lambda_position=lam_P,
        lambda_orientation=lam_O,
        Kp=k,
        Kd=Kd,
        demand=demand,
        sag_bound=(float(sag_P / k[0]), float(sag_O / k[3])),
        q_posture=joint.q_start.copy() if robot.nv > 6 else None,
    )


# --- what the families' rules share ----------------------------------------------------------



def plane_fields(
    x_0: np.ndarray, step: np.ndarray, stiffness: float, free: bool
) -> dict[str, Any]:
    """The contact plane of §11-15 (module docstring): normal n = Δx / |Δx|, stiffness K,
    rest x_r = x_0 + 0.6 Δx (contact) or x_0 + 1.2 Δx (``free``) [m]."""
    return {
        "stiffness": stiffness,
        "normal": vector(step / np.linalg.norm(step)),
        "rest_position": vector(x_0 + (1.2 if free else 0.6) * step),
    }


def task_spline(task: TaskDerivation) -> dict[str, Any]:
    """The position task's way points x_0, x_mid, x_d at t = 0, 1.5, 3 s (§10, §12-13)."""
    axes = np.column_stack([task.x_0, task.x_mid, task.x_d])  # one row of way points per axis
    return {
        "times": (0.0, 1.5, 3.0),
        "x_waypoints": vector(axes[0]),
        "y_waypoints": vector(axes[1]),
        "z_waypoints": vector(axes[2]),
    }


def pose_spline(pose: PoseDerivation) -> dict[str, Any]:
    """The pose task's way points x_mid, x_d after the start at t = 1, 2 s, a 3.5 s run."""
    return {
        "times": (0.0, 1.0, 2.0),
        "waypoints": (vector(pose.x_mid), vector(pose.x_d)),
        "duration": 3.5,
    }


def posture_fields(pose: PoseDerivation, stiffening: float = 1.0) -> dict[str, Any]:
    """The null-space posture of a redundant arm (q_s, K_null, D_null, times c and √c) or
    none."""
    if pose.q_posture is None:
        return {"q_posture": None, "K_null": 0.0, "D_null": 0.0}
    return {
        "q_posture": vector(pose.q_posture),
        "K_null": stiffening * K_NULL,
        "D_null": math.sqrt(stiffening) * D_NULL,
    }


def pose_plane(pose: PoseDerivation, free: bool) -> dict[str, Any]:
    """:func:`plane_fields` for the position part of the pose step, K = 2 k_P."""
    return plane_fields(pose.x_0[:3], pose.step, 2.0 * float(pose.Kp[0]), free)


def task_family(
    robot: Robot,
    joint: Derivation,
    setup: dict[str, Any],
    position: Callable[[TaskDerivation], dict[str, Any]],
    pose_family: type[RunConfig],
    pose: Callable[[PoseDerivation], dict[str, Any]],
) -> tuple[type[RunConfig] | None, dict[str, Any]]:
    """The common part of the operational families' rules: the position task on a 3-DoF robot
    (``position`` gives the fields; the family's own class), the pose task on an arm of nv >= 6
    (``pose``; the ``pose_family`` class); the task's numbers go to ``setup["task"]``."""
    if robot.nv >= 6:
        derivation = derive_pose(robot, joint)
        setup["task"] = derivation.to_dict()
        label = joint.robot if joint.robot in ARMS else ""
        return pose_family, {**pose(derivation), "arm": label, "q0": vector(joint.q_start)}
    task = derive_task(robot, joint)
    setup["task"] = task.to_dict()
    return None, position(task)
