"""Dynamics of report sections 2-5: energies, the joint-space model and the operational space.

Joint space (Siciliano eq. 7.82):  B(q) q̈ + C(q, q̇) q̇ + F_v q̇ + g(q) = τ − Jᵀ(q) h_e.
B comes from CRBA, C from Pinocchio's Coriolis matrix (the Christoffel-symbol C, so that
Ḃ − 2C is skew-symmetric), g and τ from RNEA. F_v is the URDF's joint damping.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import pinocchio as pin

from ppp_pin import _validate, kinematics
from ppp_pin.errors import InvalidArgumentError
from ppp_pin.robot import Robot

__all__ = [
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


def _q(robot: Robot, q: Any) -> np.ndarray:
    return _validate.configuration(robot, q)


def _v(robot: Robot, name: str, v: Any) -> np.ndarray:
    return _validate.vector(name, v, robot.nv)


def mass_matrix(robot: Robot, q: Any) -> np.ndarray:
    """Joint-space inertia B(q), (nv, nv), symmetric positive definite [kg, kg m²].

    For the PPP, B = diag(m1 + m2 + m3, m2 + m3, m3) = diag(7.76, 4.88, 2.0) (report §2.1).
    """
    q = _q(robot, q)
    B = pin.crba(robot.model, robot.data, q)
    return np.triu(B) + np.triu(B, 1).T


def coriolis_matrix(robot: Robot, q: Any, dq: Any) -> np.ndarray:
    """C(q, q̇), (nv, nv), built from the Christoffel symbols (report §3.1); zero for the PPP."""
    q, dq = _q(robot, q), _v(robot, "dq", dq)
    return np.array(pin.computeCoriolisMatrix(robot.model, robot.data, q, dq))


def gravity(robot: Robot, q: Any) -> np.ndarray:
    """g(q) = ∂U/∂q, (nv,) [N or N m]; for the PPP (0, 47.8728, 0) (report §3.2)."""
    q = _q(robot, q)
    return np.array(pin.computeGeneralizedGravity(robot.model, robot.data, q))


def nonlinear_effects(robot: Robot, q: Any, dq: Any) -> np.ndarray:
    """n(q, q̇) = C(q, q̇) q̇ + F_v q̇ + g(q), (nv,) (report §7), F_v the URDF's joint damping."""
    q, dq = _q(robot, q), _v(robot, "dq", dq)
    n = pin.nonLinearEffects(robot.model, robot.data, q, dq)
    return np.array(n) + np.asarray(robot.model.damping) * dq


def inverse_dynamics(robot: Robot, q: Any, dq: Any, ddq: Any) -> np.ndarray:
    """τ = B(q) q̈ + C(q, q̇) q̇ + g(q) by RNEA (report §4), (nv,); no friction."""
    q, dq, ddq = _q(robot, q), _v(robot, "dq", dq), _v(robot, "ddq", ddq)
    return np.array(pin.rnea(robot.model, robot.data, q, dq, ddq))


def forward_dynamics(robot: Robot, q: Any, dq: Any, tau: Any) -> np.ndarray:
    """q̈ = B⁻¹ (τ − C q̇ − F_v q̇ − g) by ABA, (nv,), with the URDF's joint damping F_v."""
    q, dq, tau = _q(robot, q), _v(robot, "dq", dq), _v(robot, "tau", tau)
    tau_net = tau - np.asarray(robot.model.damping) * dq
    return np.array(pin.aba(robot.model, robot.data, q, dq, tau_net))


def kinetic_energy(robot: Robot, q: Any, dq: Any) -> float:
    """T = ½ q̇ᵀ B(q) q̇ [J] of the links (report §2.1: 3.88 ḋ1² + 2.44 ḋ2² + ḋ3²)."""
    q, dq = _q(robot, q), _v(robot, "dq", dq)
    return float(pin.computeKineticEnergy(robot.model, robot.data, q, dq))


def potential_energy(robot: Robot, q: Any) -> float:
    """U = −Σ m_i g0ᵀ p_li [J] of the links (report §2.2: 47.8728 d2 + 27.5112)."""
    q = _q(robot, q)
    return float(pin.computePotentialEnergy(robot.model, robot.data, q))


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
    q, dq = _q(robot, q), _v(robot, "dq", dq)
    zero = np.zeros(robot.nv)
    g = inverse_dynamics(robot, q, zero, zero)
    C_dq = inverse_dynamics(robot, q, dq, zero) - g
    B = np.column_stack([inverse_dynamics(robot, q, zero, unit) - g for unit in np.eye(robot.nv)])
    return RNEModel(B=B, C_dq=C_dq, g=g)


# --- operational space (report §5) ----------------------------------------------------------

TASKS = ("position", "pose")


def _task(task: str) -> str:
    if task not in TASKS:
        raise InvalidArgumentError(f"task must be one of {TASKS}, got {task!r}")
    return task


def task_jacobian(robot: Robot, q: Any, task: str = "position") -> np.ndarray:
    """J_A of the end-effector task: (3, nv) position rows, or (6, nv) with ZYZ angle rates."""
    if _task(task) == "position":
        return kinematics.geometric_jacobian(robot, q)[:3]
    return kinematics.analytical_jacobian(robot, q)


def task_jacobian_dot_times_dq(robot: Robot, q: Any, dq: Any, task: str = "position") -> np.ndarray:
    """J̇_A q̇ of the end-effector task, (3,) or (6,)."""
    if _task(task) == "position":
        return kinematics.jacobian_dot_times_dq(robot, q, dq)[:3]
    return kinematics.analytical_jacobian_dot_times_dq(robot, q, dq)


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
    q, dq = _q(robot, q), _v(robot, "dq", dq)
    B = mass_matrix(robot, q)
    C_dq = coriolis_matrix(robot, q, dq) @ dq
    g = gravity(robot, q)
    J_A = task_jacobian(robot, q, task)
    dJ_dq = task_jacobian_dot_times_dq(robot, q, dq, task)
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


# --- unvalidated per-step kernels (internal) ------------------------------------------------


class _Terms:
    """This module's quantities for one robot without validation, for per-step use by the laws.

    Callers give q (nq,) and q̇ (nv,) as float arrays; the simulator's are finite except in
    the steps after a runaway, before its block check reports it (the kernels then return
    non-finite numbers, or raise numpy's LinAlgError, and the run stops with the runaway's
    error). Each method computes exactly what the public function of the same name computes,
    with the same floating-point operations (bit-identical results; tests pin that): the
    end-effector position task here, the pose task through :meth:`pose_and_jacobian` and
    :meth:`reduced_acceleration` (the other pose quantities through the public functions).
    """

    def __init__(self, robot: Robot) -> None:
        self.robot = robot
        self.model, self.data = robot.model, robot.data
        self.frame_id = robot.ee_frame_id
        self.nv = robot.nv
        self.damping = np.array(robot.model.damping, dtype=float)
        self.zero = np.zeros(self.nv)
        self.zero.setflags(write=False)
        self._zero_matrix = np.zeros((self.nv, self.nv))
        self._zero_matrix.setflags(write=False)
        self._pose_pieces: tuple[np.ndarray, ...] | None = None

    def mass_matrix(self, q: np.ndarray) -> np.ndarray:
        # CRBA fills the upper triangle and Pinocchio's Python binding copies it into the
        # lower one (make_symmetric) before returning data.M, so B_ij and B_ji are the same
        # bits; np.triu(B) + np.triu(B, 1).T is then B_ij + 0.0 in both triangles: B + 0.0.
        # B + 0.0 with an array of zeros: the same sum as the scalar, cheaper.
        B = pin.crba(self.model, self.data, q)
        B += self._zero_matrix
        return B

    def gravity(self, q: np.ndarray) -> np.ndarray:
        return pin.computeGeneralizedGravity(self.model, self.data, q)

    def nonlinear_effects(self, q: np.ndarray, dq: np.ndarray) -> np.ndarray:
        return pin.nonLinearEffects(self.model, self.data, q, dq) + self.damping * dq

    def task_jacobian(self, q: np.ndarray, task: str) -> np.ndarray:
        """J_A (m, nv); for the position task it also leaves the frame placement at q in data."""
        if task != "position":
            return task_jacobian(self.robot, q, task)
        # A new float64 array each call (eigenpy copies the matrix out): no np.array copy.
        J = pin.computeFrameJacobian(
            self.model, self.data, q, self.frame_id, kinematics.LOCAL_WORLD_ALIGNED
        )
        return J.reshape(6, self.nv)[:3]

    def placed_position(self) -> np.ndarray:
        """x_e at the q of the last :meth:`task_jacobian` (position task), (3,)."""
        # Its kinematics pass left oMi at q; updateFramePlacement redoes oMf = oMi * placement
        # (the same product, bit for bit) and is cheaper than reading data.oMf[frame_id].
        return pin.updateFramePlacement(self.model, self.data, self.frame_id).translation.copy()

    def pose_and_jacobian(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """x_e (6,) and J_A (6, nv) of the pose task at q: the numbers of ``task_pose(robot,
        q, "pose")`` and ``task_jacobian(robot, q, "pose")`` from one pass of each kind; the
        ZYZ angles, T⁺ and J are kept for :meth:`reduced_acceleration` at the same q."""
        J = pin.computeFrameJacobian(
            self.model, self.data, q, self.frame_id, kinematics.LOCAL_WORLD_ALIGNED
        ).reshape(6, self.nv)
        pin.framesForwardKinematics(self.model, self.data, q)
        T = self.data.oMf[self.frame_id].homogeneous
        angles = kinematics._euler_zyz(T[:3, :3])
        T_inv = kinematics._T_inverse(angles, kinematics._ANALYTICAL_DAMPING)
        self._pose_pieces = (q.copy(), angles, T_inv, J)
        return np.concatenate([T[:3, 3], angles]), kinematics._analytical(J, T_inv)

    def reduced_acceleration(
        self, q: np.ndarray, dq: np.ndarray, acceleration: np.ndarray, task: str
    ) -> np.ndarray:
        """a − J̇_A q̇ (m,) for a task acceleration a: the same numbers as
        ``acceleration - task_jacobian_dot_times_dq(robot, q, dq, task)``."""
        pin.forwardKinematics(self.model, self.data, q, dq, self.zero)
        acc = pin.getFrameClassicalAcceleration(  # J̇ q̇: the acceleration at q̈ = 0
            self.model, self.data, self.frame_id, kinematics.LOCAL_WORLD_ALIGNED
        )
        if task == "position":
            return acceleration - acc.linear  # acc (whose memory .linear reads) is alive here
        pieces = self._pose_pieces
        if pieces is None or not np.array_equal(pieces[0], q):
            self.pose_and_jacobian(q)
        _, angles, T_inv, J = self._pose_pieces  # type: ignore[misc]
        bias = kinematics._analytical_bias(angles, T_inv, J, dq, acc.vector.copy())
        return acceleration - bias
