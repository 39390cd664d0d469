"""Dynamics of report sections 2-5: energies, the joint-space model and the operational space.

Joint space (Siciliano eq. 7.82):  B(q) q̈ + C(q, q̇) q̇ + F_v q̇ + g(q) = τ − Jᵀ(q) h_e.
B comes from CRBA, C from Pinocchio's Coriolis matrix (the Christoffel-symbol C, so that
Ḃ − 2C is skew-symmetric), g and τ from RNEA. F_v is the URDF's joint damping.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from ppp_pin import _validate
from ppp_pin.robot import Robot
from ppp_pin.state import TASKS, RobotState, task_dimension

__all__ = [
    "TASKS",
    "OperationalSpaceModel",
    "RNEModel",
    "coriolis_matrix",
    "forward_dynamics",
    "gravity",
    "inverse_dynamics",
    "kinetic_energy",
    "mass_matrix",
    "nonlinear_effects",
    "operational_space",
    "potential_energy",
    "rne_model",
    "task_jacobian",
    "task_jacobian_dot_times_dq",
]


def mass_matrix(robot: Robot, q: Any) -> np.ndarray:
    """Joint-space inertia B(q), (nv, nv), symmetric positive definite [kg, kg m²].

    For the PPP, B = diag(m1 + m2 + m3, m2 + m3, m3) = diag(7.76, 4.88, 2.0) (report §2.1).
    """
    return RobotState(robot, q).B


def coriolis_matrix(robot: Robot, q: Any, dq: Any) -> np.ndarray:
    """C(q, q̇), (nv, nv), built from the Christoffel symbols (report §3.1); zero for the PPP."""
    return RobotState(robot, q, dq).C


def gravity(robot: Robot, q: Any) -> np.ndarray:
    """g(q) = ∂U/∂q, (nv,) [N or N m]; for the PPP (0, 47.8728, 0) (report §3.2)."""
    return RobotState(robot, q).g


def nonlinear_effects(robot: Robot, q: Any, dq: Any) -> np.ndarray:
    """n(q, q̇) = C(q, q̇) q̇ + F_v q̇ + g(q), (nv,) (report §7), F_v the URDF's joint damping."""
    return RobotState(robot, q, dq).n


def inverse_dynamics(robot: Robot, q: Any, dq: Any, ddq: Any) -> np.ndarray:
    """τ = B(q) q̈ + C(q, q̇) q̇ + g(q) by RNEA (report §4), (nv,); no friction."""
    state = RobotState(robot, q, dq)
    return state.rnea(_validate.vector("ddq", ddq, robot.nv))


def forward_dynamics(robot: Robot, q: Any, dq: Any, tau: Any) -> np.ndarray:
    """q̈ = B⁻¹ (τ − C q̇ − F_v q̇ − F_s sign q̇ − g) by ABA, (nv,), with the URDF's joint
    damping F_v and friction F_s."""
    state = RobotState(robot, q, dq)
    return state.forward_dynamics(_validate.vector("tau", tau, robot.nv))


def kinetic_energy(robot: Robot, q: Any, dq: Any) -> float:
    """T = ½ q̇ᵀ B(q) q̇ [J] of the links (report §2.1: 3.88 ḋ1² + 2.44 ḋ2² + ḋ3²)."""
    return RobotState(robot, q, dq).kinetic_energy


def potential_energy(robot: Robot, q: Any) -> float:
    """U = −Σ m_i g0ᵀ p_li [J] of the links (report §2.2: 47.8728 d2 + 27.5112)."""
    return RobotState(robot, q).potential_energy


@dataclass(frozen=True)
class RNEModel:
    """B, C q̇ and g recovered from RNEA alone, as report §4 does."""

    B: np.ndarray
    C_dq: np.ndarray
    g: np.ndarray


def rne_model(robot: Robot, q: Any, dq: Any) -> RNEModel:
    """B, C q̇, g from RNEA alone.

    g = τ(q, 0, 0); C q̇ = τ(q, q̇, 0) − g; column i of B = τ(q, 0, eᵢ) − g.
    """
    moving, still = RobotState(robot, q, dq), RobotState(robot, q)
    zero = np.zeros(robot.nv)
    g = still.rnea(zero)
    C_dq = moving.rnea(zero) - g
    B = np.column_stack([still.rnea(unit) - g for unit in np.eye(robot.nv)])
    return RNEModel(B=B, C_dq=C_dq, g=g)


# --- operational space (report §5) ----------------------------------------------------------


def task_jacobian(robot: Robot, q: Any, task: str = "position") -> np.ndarray:
    """J_A of the end-effector task: (3, nv) position rows, or (6, nv) with ZYZ angle rates."""
    task_dimension(task)
    return RobotState(robot, q).task_jacobian(task)


def task_jacobian_dot_times_dq(robot: Robot, q: Any, dq: Any, task: str = "position") -> np.ndarray:
    """J̇_A q̇ of the end-effector task, (3,) or (6,)."""
    task_dimension(task)
    return RobotState(robot, q, dq).task_bias(task)


@dataclass(frozen=True)
class OperationalSpaceModel:
    """B_A(x) ẍ + C_A(x, ẋ) ẋ + g_A(x) = u − u_e (report §5.2), for one state.

    Attributes:
        B_A: task-space inertia, (m, m) [kg].
        C_A_xdot: C_A(x, ẋ) ẋ, (m,) [N].
        g_A: task-space gravity, (m,) [N].
        J_A: task Jacobian, (m, nv).
        damped: whether J_A B⁻¹ J_Aᵀ was near-singular and inverted with damping.
    """

    B_A: np.ndarray
    C_A_xdot: np.ndarray
    g_A: np.ndarray
    J_A: np.ndarray
    damped: bool

    def u(self, ddx: Any, u_e: Any | None = None) -> np.ndarray:
        """u = B_A ẍ + C_A ẋ + g_A + u_e, (m,)."""
        m = self.B_A.shape[0]
        ddx = _validate.vector("ddx", ddx, m)
        u_e = np.zeros(m) if u_e is None else _validate.vector("u_e", u_e, m)
        return self.B_A @ ddx + self.C_A_xdot + self.g_A + u_e


def operational_space(
    robot: Robot,
    q: Any,
    dq: Any,
    task: str = "position",
    singular_tol: float = 1e-8,
    damping: float = 1e-4,
) -> OperationalSpaceModel:
    """Operational-space model by the general formulas of report §5.1:

    .. math::
        B_A = (J_A B^{-1} J_A^T)^{-1}, \\quad
        C_A \\dot x = B_A J_A B^{-1} C \\dot q - B_A \\dot J_A \\dot q, \\quad
        g_A = B_A J_A B^{-1} g

    For the PPP's position task B_A = diag(7.76, 2.0, 4.88), g_A = (0, 0, 47.8728).
    Near a singularity (smallest eigenvalue of J_A B⁻¹ J_Aᵀ below ``singular_tol``)
    the inverse is damped: (J_A B⁻¹ J_Aᵀ + λ² I)⁻¹ with λ = ``damping``.
    """
    task_dimension(task)
    state = RobotState(robot, q, dq)
    B, C_dq, g = state.B, state.C.dot(state.dq), state.g
    J_A, dJ_dq = state.task_jacobian(task), state.task_bias(task)
    B_inv_JT = np.linalg.solve(B, J_A.T)
    lambda_inv = J_A @ B_inv_JT
    lambda_inv = 0.5 * (lambda_inv + lambda_inv.T)
    damped = bool(np.linalg.eigvalsh(lambda_inv)[0] < singular_tol)
    if damped:
        lambda_inv = lambda_inv + damping**2 * np.eye(len(lambda_inv))
    B_A = np.linalg.inv(lambda_inv)
    B_A = 0.5 * (B_A + B_A.T)
    projector = B_A @ B_inv_JT.T  # B_A J_A B⁻¹
    return OperationalSpaceModel(
        B_A=B_A,
        C_A_xdot=projector @ C_dq - B_A @ dJ_dq,
        g_A=projector @ g,
        J_A=J_A,
        damped=damped,
    )
