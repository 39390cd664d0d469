"""The end-effector task that the operational-space and interaction laws share (report §9-15).

The task x is the end effector's position, ``task="position"`` (m = 3, the PPP's task: its
orientation is constant), or its pose with ZYZ Euler angles, ``task="pose"`` (m = 6,
x = (p, φ), for a 6-DoF arm). x_e, J_A and J̇_A q̇ come from the robot state
(:meth:`~ppp_pin.state.RobotState.task_pose`, ``task_jacobian``, ``task_bias``), so no law
assumes the PPP's constant J_A, J̇_A q̇ = 0 or C = 0.

The task error is x̃ = x_d − x_e; for the pose task its orientation part is the ZYZ angle
difference φ_d − φ_e wrapped into (−π, π] (Siciliano §3.7.3, the analytical orientation
error), valid away from the representation singularity sin θ = 0.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ppp_pin import _validate, linalg
from ppp_pin.control.deprecated import old_arguments
from ppp_pin.control.gains import gain_matrix
from ppp_pin.control.redundancy import Redundancy
from ppp_pin.errors import DimensionError
from ppp_pin.robot import Robot
from ppp_pin.rotations import wrap_angles
from ppp_pin.state import TASKS, RobotState, task_dimension

__all__ = [
    "TASK_DIMENSIONS",
    "check_task_size",
    "contact_torque",
    "measured_force",
    "resolved_acceleration_torque",
    "set_up_task_law",
    "split_pose_signals",
    "task_dimension",
    "task_error",
    "task_force",
    "task_pose",
    "with_redundancy",
]

#: Dimension m of each end-effector task.
TASK_DIMENSIONS = TASKS

#: Where a pose task's 6-vector signal logs its last three components (ZYZ angles [rad] and
#: their rates, or moments [N m]); its first three stay under the signal's own name.
_ANGULAR_PART = {
    "x_d": "phi_d",
    "dx_d": "dphi_d",
    "ddx_d": "ddphi_d",
    "x_t": "phi_t",
    "f_d": "mu_d",
}


def split_pose_signals(task: str, signals: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """The signals to log: unchanged for the position task; for the pose task each (N, 6)
    signal named in ``x_d, dx_d, ddx_d, x_t, f_d`` becomes its position or force part [m, N]
    under its own name and its orientation or moment part [rad, N m] under ``phi_d``,
    ``dphi_d``, ``ddphi_d``, ``phi_t`` or ``mu_d``."""
    if task != "pose":
        return signals
    out: dict[str, np.ndarray] = {}
    for key, value in signals.items():
        angular = _ANGULAR_PART.get(key)
        if angular is None:
            out[key] = value
        else:
            out[key] = np.ascontiguousarray(value[..., :3])
            out[angular] = np.ascontiguousarray(value[..., 3:])
    return out


def task_pose(robot: Robot, q: Any, task: str = "position") -> np.ndarray:
    """x_e of the task, (m,): the end-effector position [m], then (pose) its ZYZ angles [rad]."""
    task_dimension(task)
    return RobotState(robot, q).task_pose(task)


def task_error(x_d: Any, x: Any, task: str = "position") -> np.ndarray:
    """x̃ = x_d − x, (m,); for the pose task the angle differences are wrapped into (−π, π]."""
    m = task_dimension(task)
    error = _validate.vector("x_d", x_d, m) - _validate.vector("x", x, m)
    return error if m == 3 else wrap_angles(error)


def task_force(h_e: Any, task: str = "position") -> np.ndarray:
    """The task-space force h_A = T_Aᵀ [f; μ] of the measured end-effector force f = h_e, (m,).

    The environment pushes on the end-effector point only (μ = 0), so h_A = f for the
    position task and (f, 0, 0, 0) for the pose task.
    """
    m = task_dimension(task)
    force = _validate.vector("h_e", h_e, 3)
    return force if m == 3 else np.concatenate([force, np.zeros(3)])


def measured_force(state: RobotState, task: str) -> np.ndarray:
    """h_A of the state's measured force, unchecked (the laws' per-sample form of
    :func:`task_force`): h_e (position task) or (h_e, 0, 0, 0) (pose)."""
    return state.h_e if task == "position" else np.concatenate([state.h_e, np.zeros(3)])


def contact_torque(robot: Robot, q: Any, h_e: Any) -> np.ndarray:
    """J_Pᵀ(q) h_e, (nv,): the joint torques that balance the force h_e [N] at the end effector."""
    return RobotState(robot, q, h_e=h_e).contact_torque


def check_task_size(robot: Robot, task: str, law: str, redundancy: Redundancy | None) -> None:
    """Refuse a task whose J_A the law cannot invert: without ``redundancy`` J_A must be square
    (m = nv); with it, m ≤ nv and the posture has nv joints."""
    m = task_dimension(task)
    if redundancy is not None:
        redundancy.check(robot.nv, law)
        if m > robot.nv:
            raise DimensionError(
                f"{law}: task {task!r} has m = {m} > nv = {robot.nv} of {robot.name!r}"
            )
        return
    if m != robot.nv:
        raise DimensionError(
            f"{law} inverts J_A, so the task dimension must equal the robot's nv: "
            f"task {task!r} has m = {m}, {robot.name!r} has nv = {robot.nv} "
            f"(use task='position' for a 3-DoF robot, 'pose' for a 6-DoF one, or give a "
            f"Redundancy for a redundant or singular arm)"
        )


def set_up_task_law(law: Any, *gains: str, mass: str | None = None) -> None:
    """A task-space law's construction, in this order: its model checked against its task
    (laws with a ``redundancy`` field: J_A square unless one is given), its inertia ``mass``
    (positive definite; its inverse kept as ``<mass>_inv``), then its ``gains``, each a gain
    matrix of the task's size (:func:`~ppp_pin.control.gains.gain_matrix`)."""
    m = task_dimension(law.task)
    if hasattr(law, "redundancy"):
        check_task_size(law.model, law.task, type(law).__name__, law.redundancy)
    if mass is not None:
        matrix = gain_matrix(mass, getattr(law, mass), m, positive=True)
        inverse = np.linalg.inv(matrix)
        inverse.setflags(write=False)
        object.__setattr__(law, mass, matrix)
        object.__setattr__(law, f"{mass}_inv", inverse)
    for name in gains:
        object.__setattr__(law, name, gain_matrix(name, getattr(law, name), m))


def with_redundancy(gains: dict[str, Any], redundancy: Redundancy | None) -> dict[str, Any]:
    """``gains`` with the law's J_A⁻¹ written as J_A^# and the redundancy's terms, if any."""
    if redundancy is None:
        return gains
    out = dict(gains)
    law = str(out["law"]).replace("J_A^-1", "J_A#")
    if redundancy.q_posture is not None:
        law += " + (I - J_A^T J_A#^T) tau_0"
    out["law"] = law
    out.update(redundancy.gains())
    return out


def resolved_acceleration_torque(
    state: RobotState,
    acceleration: Any,
    task: str = "position",
    redundancy: Redundancy | None = None,
    *old: Any,
    contact: bool = False,
) -> np.ndarray:
    """τ = B(q) J_A⁻¹(q) (a − J̇_A q̇) + n(q, q̇) [+ J_Pᵀ h_e] for a task acceleration a (m,).

    The inverse-dynamics core of report §10, 12, 13, 14 and 15: y = J_A⁻¹ (a − J̇_A q̇), then
    τ = B y + n in one RNEA pass (:meth:`~ppp_pin.state.RobotState.required_torque`), with
    n = C q̇ + F_v q̇ + g, and with ``contact`` the torque J_Pᵀ h_e that balances the
    state's measured force. Without ``redundancy`` J_A must be square (m = nv). With it,
    J_A⁻¹ becomes the dynamically consistent, singularity-damped inverse J_A^# and the
    null-space posture torque is added (:mod:`ppp_pin.control.redundancy`):
    τ = B J_A^# (a − J̇_A q̇) + n + (I − J_Aᵀ J_A^{#T}) τ_0.

    The 0.1 form ``(robot, q, dq, acceleration, task, h_e, redundancy)`` still works for one
    release, with a DeprecationWarning.
    """
    if not isinstance(state, RobotState):
        given = old_arguments(
            resolved_acceleration_torque,
            ("robot", "q", "dq", "acceleration", "task", "h_e", "redundancy"),
            (state, acceleration, task, redundancy, *old),
            4,
            "state, acceleration, task, redundancy, contact=...",
        )
        robot = given["robot"]
        task = "position" if given["task"] is None else given["task"]
        state = RobotState(robot, given["q"], given["dq"], given["h_e"])
        acceleration = given["acceleration"]
        redundancy = given["redundancy"]
        contact = given["h_e"] is not None
    m = task_dimension(task)
    acceleration = _validate.vector("acceleration", acceleration, m)
    J_A = state.task_jacobian(task)
    reduced = acceleration - state.task_bias(task)
    if redundancy is None:
        try:
            y = linalg.solve(J_A, reduced)
        except np.linalg.LinAlgError as exc:
            raise linalg.singular_matrix(
                "J_A", J_A, state.q,
                "start away from the singularity (e.g. another q_start) or give the law a "
                "Redundancy, the damped inverse J_A# the arms use",
            ) from exc
        tau = state.required_torque(y)
    else:
        inverse = redundancy.inverse(J_A, state.B)
        tau = state.required_torque(inverse.J_sharp.dot(reduced))
        tau = tau + redundancy.null_space_torque(J_A, inverse, state.q, state.dq)
    if contact and state.in_contact:
        tau = tau + state.contact_torque
    return tau
