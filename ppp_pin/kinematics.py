"""Kinematics of report section 1: DH table, direct, inverse and differential kinematics.

Conventions: every transform is a 4x4 homogeneous matrix in the base frame Σ_B; every
Jacobian is (6, nv) with the linear rows first, expressed in axes aligned with Σ_B
(Pinocchio's ``LOCAL_WORLD_ALIGNED``); Euler angles are ZYZ, φ = (φ, θ, ψ) with
R = Rz(φ) Ry(θ) Rz(ψ) (Siciliano et al., *Robotics*, eq. 2.18).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from functools import lru_cache
from typing import Any

import numpy as np
import pinocchio as pin

from ppp_pin import _validate
from ppp_pin.errors import DimensionError, FrameNotFoundError, ReachabilityError, URDFError
from ppp_pin.robot import Robot, configuration, data_dir
from ppp_pin.robot.cards import Card, load_card
from ppp_pin.rotations import T_zyz, T_zyz_dot, dh_transform, euler_zyz, rotation_zyz
from ppp_pin.state import ANALYTICAL_DAMPING, RobotState

__all__ = [
    "PPP_DH_FRAMES",
    "DHRow",
    "T_zyz",
    "T_zyz_dot",
    "analytical_jacobian",
    "analytical_jacobian_dot_times_dq",
    "dh_chain",
    "dh_table",
    "dh_transform",
    "euler_zyz",
    "forward",
    "frame_transforms",
    "geometric_jacobian",
    "inverse",
    "inverse_numeric",
    "jacobian_dot",
    "jacobian_dot_times_dq",
    "rotation_zyz",
]


#: DH frame of the report (key) and the URDF frame that carries it (value).
PPP_DH_FRAMES = {"B_T_0": "link0", "B_T_1": "link1", "B_T_2": "link2", "B_T_E": "ee"}


@dataclass(frozen=True)
class DHRow:
    """One row of a standard Denavit-Hartenberg table, A = Rz(θ) Tz(d) Tx(a) Rx(α).

    Attributes:
        name: the pair of frames, e.g. ``"0-1"``.
        theta: joint angle θ [rad] (constant here: every joint of the PPP is prismatic).
        alpha: twist α [rad].
        a: link length [m].
        d: offset of d [m]; the row's d is ``d + q[joint]`` when ``joint`` is not None.
        joint: index of the prismatic joint variable in this row, or None for a fixed row.
    """

    name: str
    theta: float
    alpha: float
    a: float
    d: float
    joint: int | None = None

    @property
    def d_text(self) -> str:
        """The d column as the report prints it, e.g. ``"d1 + 0.2"``."""
        if self.joint is None:
            return f"{self.d:g}"
        sign = "+" if self.d >= 0 else "-"
        return f"d{self.joint + 1} {sign} {abs(self.d):g}"


def dh_table() -> tuple[DHRow, ...]:
    """The report's Table 1 (c0 = 0.4, c1 = 0.2, c2 = 0.1498, c3 = 0.2502 m), read from the
    PPP's robot card ``urdf/ppp.toml`` (the one place the table is written).

    Rows B-0 (the card's ``[base]``), 0-1, 1-2 and 2-E (its joints d1, d2, d3; the end
    effector is Σ_3 itself, so the last joint's frame is named E as in the report).
    """
    return _card_table(data_dir() / "ppp.toml")


@lru_cache(maxsize=4)
def _card_table(path: Any) -> tuple[DHRow, ...]:
    return _dh_rows(load_card(path))


def _dh_rows(card: Card) -> tuple[DHRow, ...]:
    """A prismatic card's DH rows: B-0 (a DH ``[base]``), one row per joint, n-E (a DH
    ``[ee]``); with no ``[ee]`` offset the last joint's frame is E."""
    if card.base.dh is None:
        raise URDFError(f"robot card {card.name!r}: [base] is not a DH row (theta, alpha, a, d)")
    revolute = [joint.name for joint in card.joints if joint.type != "prismatic"]
    if revolute:
        raise URDFError(f"robot card {card.name!r}: DHRow holds prismatic joints, got {revolute}")
    ee_is_last = card.ee.dh is None and np.array_equal(card.ee.matrix, np.eye(4))
    if card.ee.dh is None and not ee_is_last:
        raise URDFError(f"robot card {card.name!r}: [ee] is not a DH row (theta, alpha, a, d)")
    n = len(card.joints)
    rows = [DHRow("B-0", *card.base.dh)]
    for index, joint in enumerate(card.joints):
        frame = "E" if ee_is_last and index == n - 1 else str(index + 1)
        rows.append(DHRow(f"{index}-{frame}", joint.theta, joint.alpha, joint.a, joint.d, index))
    if card.ee.dh is not None:
        rows.append(DHRow(f"{n}-E", *card.ee.dh))
    return tuple(rows)


def dh_chain(q: Any, table: Sequence[DHRow] | None = None) -> dict[str, np.ndarray]:
    """Cumulative DH transforms B_T_i for the joint values q [m].

    Returns ``{"B_T_0", "B_T_1", "B_T_2", "B_T_E"}`` for the report's table: the frame after
    each row, named by the row's second frame.
    """
    rows = tuple(dh_table() if table is None else table)
    n_joints = sum(row.joint is not None for row in rows)
    q = _validate.vector("q", q, n_joints)
    transforms: dict[str, np.ndarray] = {}
    current = np.eye(4)
    for row in rows:
        d = row.d + (q[row.joint] if row.joint is not None else 0.0)
        current = current @ dh_transform(row.theta, row.alpha, row.a, d)
        transforms[f"B_T_{row.name.split('-')[1]}"] = current
    return transforms


def _state(robot: Robot, q: Any, dq: Any | None = None, frame: str | None = None) -> RobotState:
    return RobotState(robot, q, dq, frame=frame)


def frame_transforms(robot: Robot, q: Any) -> dict[str, np.ndarray]:
    """B_T_0, B_T_1, B_T_2, B_T_E of the report, read from Pinocchio's frame placements.

    Only for a robot that carries the report's DH frames (the packaged PPP).
    """
    q = configuration(robot, q)
    missing = [frame for frame in PPP_DH_FRAMES.values() if not robot.model.existFrame(frame)]
    if missing:
        raise FrameNotFoundError(
            f"{robot.name!r} lacks the DH frames {missing}: frame_transforms needs the PPP's "
            f"frames {list(PPP_DH_FRAMES.values())}"
        )
    return {key: _state(robot, q, frame=frame).T_base_ee for key, frame in PPP_DH_FRAMES.items()}


def forward(robot: Robot, q: Any, frame: str | None = None) -> np.ndarray:
    """4x4 transform of the end effector (or ``frame``) in the base frame."""
    return _state(robot, q, frame=frame).T_base_ee


def geometric_jacobian(robot: Robot, q: Any, frame: str | None = None) -> np.ndarray:
    """Geometric Jacobian J(q), (6, nv): [ṗ; ω] = J q̇, base-aligned axes, linear rows first."""
    return _state(robot, q, frame=frame).J_base


def jacobian_dot(robot: Robot, q: Any, dq: Any, frame: str | None = None) -> np.ndarray:
    """Time derivative J̇(q, q̇) of :func:`geometric_jacobian`, (6, nv)."""
    return _state(robot, q, dq, frame).J_dot


def jacobian_dot_times_dq(robot: Robot, q: Any, dq: Any, frame: str | None = None) -> np.ndarray:
    """J̇ q̇, (6,): the classical acceleration [p̈; ω̇] of the frame at q̈ = 0."""
    return _state(robot, q, dq, frame).dJ_dq


def analytical_jacobian(
    robot: Robot,
    q: Any,
    frame: str | None = None,
    branch: int = 1,
    damping: float = ANALYTICAL_DAMPING,
) -> np.ndarray:
    """Analytical Jacobian J_A = T_A(φ)⁻¹ J, (6, nv), with ZYZ Euler-angle rates as angular rows.

    T_A = diag(I, T(φ)) (Siciliano eq. 3.66). Near a representation singularity
    (|sin θ| small) T(φ) is inverted by damped least squares, T⁺ = Tᵀ (T Tᵀ + λ² I)⁻¹ with
    λ = ``damping``; away from it the damping changes J_A by O(λ²).
    """
    state = RobotState(robot, q, frame=frame, zyz_branch=branch, analytical_damping=damping)
    return state.task_jacobian("pose")


def analytical_jacobian_dot_times_dq(
    robot: Robot,
    q: Any,
    dq: Any,
    frame: str | None = None,
    branch: int = 1,
    damping: float = ANALYTICAL_DAMPING,
) -> np.ndarray:
    """J̇_A q̇, (6,): linear part p̈ at q̈ = 0; angular part T⁻¹ (J̇_O q̇ − Ṫ φ̇)."""
    state = RobotState(robot, q, dq, frame=frame, zyz_branch=branch, analytical_damping=damping)
    return state.task_bias("pose")


# --- inverse kinematics -------------------------------------------------------------------


def _target(target: Any) -> tuple[np.ndarray, np.ndarray | None]:
    try:
        array = np.asarray(target, dtype=float)
    except (TypeError, ValueError) as exc:
        raise DimensionError(
            f"target must be a 3-vector position [m] or a 4x4 pose, got {target!r}"
        ) from exc
    if array.shape == (3,):
        return _validate.vector("target", array, 3), None
    if array.shape == (4, 4):
        array = _validate.matrix("target", array, (4, 4))
        return array[:3, 3].copy(), array[:3, :3].copy()
    raise DimensionError(
        f"target must be a 3-vector position [m] or a 4x4 pose, got shape {array.shape}"
    )


def _check_limits(robot: Robot, q: np.ndarray, tol: float) -> None:
    outside = [
        f"{name} = {value:.6g} not in [{low:.6g}, {high:.6g}]"
        for name, value, low, high in zip(robot.joint_names, q, robot.q_lower, robot.q_upper)
        if value < low - tol or value > high + tol
    ]
    if outside:
        raise ReachabilityError("target outside the joint limits: " + "; ".join(outside))


def _is_cartesian(robot: Robot) -> bool:
    return all(joint.shortname().startswith("JointModelP") for joint in robot.model.joints[1:])


def inverse(
    robot: Robot,
    target: Any,
    q0: Any | None = None,
    tol: float = 1e-9,
    orientation_tol: float = 1e-6,
) -> np.ndarray:
    """Joint values q reaching ``target`` (a position [m] or a 4x4 pose) with the end effector.

    For an all-prismatic robot such as the PPP the solution is in closed form: the
    orientation is constant and the position is affine in q, p(q) = p(0) + J_P q, so
    q = J_P⁻¹ (p − p(0)); for the report's PPP this is d1 = x − 0.2, d2 = z − 0.2502,
    d3 = y − 0.2. Other robots use :func:`inverse_numeric`.

    Raises:
        ReachabilityError: the target needs joints outside their limits, or asks for an
            orientation the robot cannot take.
    """
    position, rotation = _target(target)
    if not _is_cartesian(robot):
        return inverse_numeric(robot, target, q0=q0)
    q_zero = robot.neutral()
    T_zero = forward(robot, q_zero)
    J_P = geometric_jacobian(robot, q_zero)[:3]
    if rotation is not None:
        angle = np.linalg.norm(pin.log3(T_zero[:3, :3].T @ rotation))
        if angle > orientation_tol:
            raise ReachabilityError(
                f"unreachable orientation: {robot.name!r} keeps its end-effector rotation "
                f"fixed at {np.round(T_zero[:3, :3], 6).tolist()}; the target differs by "
                f"{angle:.3g} rad"
            )
    q, _, rank, _ = np.linalg.lstsq(J_P, position - T_zero[:3, 3], rcond=None)
    if rank < 3 or np.linalg.norm(J_P @ q - (position - T_zero[:3, 3])) > 1e-9:
        raise ReachabilityError(f"position {position.tolist()} is outside the robot's reach")
    _check_limits(robot, q, tol)
    return q


def inverse_numeric(
    robot: Robot,
    target: Any,
    q0: Any | None = None,
    damping: float = 1e-3,
    tol: float = 1e-10,
    max_iterations: int = 1000,
    frame: str | None = None,
    max_step: float = 0.5,
) -> np.ndarray:
    """Damped-least-squares IK for any robot, clamped to the joint limits.

    .. math::
        \\Delta q = -J_e^T (J_e J_e^T + \\lambda^2 I)^{-1} e

    A 3-vector target is a position task: e = p(q) − p_d in base axes, J_e the linear rows of
    the base-aligned Jacobian. A 4x4 target is a pose task: e = log6(T_d⁻¹ T(q)) in the
    frame's axes and J_e = Jlog6(T_d⁻¹ T(q)) J_local, the exact Jacobian of that error.
    Each step is scaled down to at most ``max_step`` (norm, rad or m) so that far targets do
    not overshoot.

    Raises:
        ReachabilityError: no configuration within the joint limits reaches the target
            (the message gives the remaining error).
    """
    position, rotation = _target(target)
    q = robot.neutral() if q0 is None else configuration(robot, q0)
    max_step = _validate.positive_scalar("max_step", max_step)
    lower, upper = robot.q_lower, robot.q_upper
    state = RobotState(robot, q, frame=frame)
    oMd = None if rotation is None else pin.SE3(rotation, position)
    error_norm = np.inf
    for _ in range(max_iterations):
        state.update(q)
        if oMd is None:
            error = state.position - position
            J = state.J_P
        else:
            T = state.T_base_ee
            dMf = oMd.actInv(pin.SE3(T[:3, :3], T[:3, 3]))  # T_d⁻¹ T(q): identity at the target
            error = pin.log6(dMf).vector
            R_T = T[:3, :3].T  # the frame's own axes: J_local = diag(Rᵀ, Rᵀ) J_base
            J_local = np.vstack([R_T.dot(state.J_base[:3]), R_T.dot(state.J_base[3:])])
            J = pin.Jlog6(dMf) @ J_local
        error_norm = float(np.linalg.norm(error))
        if error_norm < tol:
            return q
        step = -J.T @ np.linalg.solve(J @ J.T + damping**2 * np.eye(J.shape[0]), error)
        step_norm = float(np.linalg.norm(step))
        if step_norm > max_step:
            step *= max_step / step_norm
        q = np.clip(pin.integrate(robot.model, q, step), lower, upper)
    raise ReachabilityError(
        f"inverse kinematics did not reach the target within the joint limits after "
        f"{max_iterations} iterations (remaining error {error_norm:.3g})"
    )
