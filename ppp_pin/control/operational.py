"""Operational-space motion control: PD with gravity compensation (§9), inverse dynamics (§10).

The task (``"position"`` or ``"pose"``), its error and the resolved-acceleration core are those
of :mod:`ppp_pin.control.task`, re-exported here.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass
from typing import Any

import numpy as np
import pinocchio as pin

from ppp_pin.control.deprecated import old_arguments
from ppp_pin.control.linear import (
    EXACT_ERROR_DYNAMICS,
    TorqueDerivatives,
    check_covered,
    jacobian_derivatives,
    resolved_derivatives,
    transpose_product,
)
from ppp_pin.control.redundancy import Redundancy
from ppp_pin.control.references import SampledReference, TaskReference
from ppp_pin.control.task import (
    TASK_DIMENSIONS,
    contact_torque,
    resolved_acceleration_torque,
    set_up_task_law,
    split_pose_signals,
    task_dimension,
    task_error,
    task_force,
    task_pose,
    with_redundancy,
)
from ppp_pin.environment import spring_balance
from ppp_pin.robot import Robot
from ppp_pin.state import RobotState
from ppp_pin.trajectory import Trajectory

__all__ = [
    "TASK_DIMENSIONS",
    "OperationalInverseDynamics",
    "OperationalPD",
    "TaskTracking",
    "contact_torque",
    "old_task_call",
    "resolved_acceleration_torque",
    "spring_equilibrium",
    "task_dimension",
    "task_error",
    "task_force",
    "task_pose",
    "tracking_acceleration",
    "tracking_derivatives",
    "with_redundancy",
]


def old_task_call(
    law: Any, names: tuple[str, ...], values: tuple[Any, ...], required: int | None = None
) -> tuple[RobotState, dict[str, Any]]:
    """The state (q, q̇ and the measured ``h_e`` if named) and the other arguments of a
    0.1-style ``torque(q, dq, ...)`` call of a task-space law, after a DeprecationWarning;
    ``required``: how many of ``names`` must be given (default all)."""
    count = len(names) if required is None else required
    given = old_arguments(law, names, values, count, "state, reference")
    state = RobotState(law.model, given["q"], given["dq"], given.get("h_e"))
    return state, given


def tracking_acceleration(
    law: Any, state: RobotState, reference: TaskReference
) -> np.ndarray:
    """a = ẍ + K_D (ẋ − J_A q̇) + K_P (x − x_e), (m,): the task acceleration that makes x_e
    track the reference x, ẋ, ẍ with the law's ``Kp``, ``Kd`` on its ``task``."""
    task = law.task
    J_A = state.task_jacobian(task)
    error = state.task_error(reference.x, task)
    return reference.ddx + law.Kd.dot(reference.dx - J_A.dot(state.dq)) + law.Kp.dot(error)


def tracking_derivatives(
    law: Any, state: RobotState, reference: TaskReference, contact: bool
) -> TorqueDerivatives:
    """The torque derivatives of a law that resolves :func:`tracking_acceleration` a
    (position task, q̇ = 0): ∂a/∂q = −K_P J_P, ∂a/∂q̇ = −K_D J_P, ∂a/∂(x, ẋ, ẍ) =
    (K_P, K_D, I), through :func:`~ppp_pin.control.linear.resolved_derivatives`."""
    own = state.of(law.model)
    check_covered(law, own)
    J = own.J_P
    acceleration = tracking_acceleration(law, own, reference)
    partials = (-law.Kp @ J, -law.Kd @ J, np.zeros((3, 3)), (law.Kp, law.Kd, np.eye(3)))
    return resolved_derivatives(own, acceleration, *partials, contact=contact)


def spring_equilibrium(stiffness: np.ndarray, loop: Any) -> tuple[np.ndarray, str]:
    """x_e* of a task law of active stiffness K_P at rest at ``loop.set_point`` x_d against
    ``loop.environment``: x_e* = x_d in free space, else the springs in series
    K_P (x_d − x_e) = K n nᵀ (x_e − x_r) (:func:`~ppp_pin.environment.spring_balance`)."""
    environment, x_d = loop.environment, np.asarray(loop.set_point, float)
    x_star = x_d.copy()
    x_star[:3] = spring_balance(stiffness[:3, :3], x_d[:3], environment)
    if environment is None or environment.penetration(x_d[:3]) <= 0:
        return x_star, "x_e* = x_d"
    return x_star, (
        "K_P (x_d - x_e) = K n n^T (x_e - x_r): x_e = (K_P x_d + K x_r)/(K_P + K) along n"
    )


@dataclass(frozen=True, kw_only=True, eq=False)
class OperationalPD:
    """Operational-space PD control with gravity compensation (report §9).

    .. math:: \\tau = g(q) + J_A^T(q) K_P \\tilde x - J_A^T(q) K_D J_A(q) \\dot q,
              \\qquad \\tilde x = x_d - x_e

    For a constant x_d the equilibrium is x_e = x_d (Siciliano §8.6.1). Without g(q)
    (``gravity_compensation=False``) it is K_P x̃ = g_A, i.e. x_e = x_d − K_P⁻¹ g_A: for the
    PPP the end effector settles g_A,z / K_P,z below x_d,z (report §9, third position plot).

    On a redundant arm (nv > m) the PD leaves the self-motion free; ``null_space`` adds the
    posture torque of a :class:`~ppp_pin.control.redundancy.Redundancy` projected into the
    task's null space with the dynamically consistent inverse, (I − J_Aᵀ J_A^{#T}) τ_0. For an
    undamped J_A^# (away from singularities), J_A^{#T} (I − J_Aᵀ J_A^{#T}) = 0, so the
    equilibria above are unchanged: J_A^{#T} applied to the rest condition gives K_P x̃ = 0
    (with g) or K_P x̃ = J_A^{#T} g (without). Where the redundancy damps J_A^# the rest is
    the joint-space condition J_Aᵀ K_P x̃ + (I − J_Aᵀ J_A^{#T}) τ_0 [+ g] = g.

    Attributes:
        model: the robot model the law uses for g(q) and J_A (may differ from the plant).
        Kp: stiffness K_P [N/m] (N m/rad on angles), (m, m), symmetric positive semi-definite.
        Kd: damping K_D [N s/m], (m, m).
        gravity_compensation: include g(q).
        task: ``"position"`` or ``"pose"`` (:mod:`ppp_pin.control.task`).
        null_space: None, or a Redundancy with a ``q_posture`` whose posture torque is added
            in the task's null space (a redundant arm).
    """

    model: Robot
    Kp: Any
    Kd: Any
    gravity_compensation: bool = True
    task: str = "position"
    null_space: Redundancy | None = None

    def __post_init__(self) -> None:
        set_up_task_law(self, "Kp", "Kd")
        if self.null_space is not None:
            self.null_space.check(self.model.nv, type(self).__name__)

    def torque(self, state: RobotState, reference: TaskReference, *old: Any) -> np.ndarray:
        """τ (nv,) for the state (q, q̇) and the set point x_d of ``reference`` (m,)."""
        if not isinstance(state, RobotState):
            state, given = old_task_call(self, ("q", "dq", "x_d"), (state, reference, *old))
            reference = TaskReference(given["x_d"])
        own = state.of(self.model)
        J_A = own.task_jacobian(self.task)
        error = own.task_error(reference.x, self.task)
        tau = J_A.T.dot(self.Kp.dot(error) - self.Kd.dot(J_A.dot(own.dq)))
        if self.null_space is not None and self.null_space.q_posture is not None:
            inverse = self.null_space.inverse(J_A, own.B)
            tau = tau + self.null_space.null_space_torque(J_A, inverse, own.q, own.dq)
        return tau + own.g if self.gravity_compensation else tau

    def torque_derivatives(self, state: RobotState, reference: TaskReference) -> TorqueDerivatives:
        """Position task without null-space term, at q̇ = 0, with f = K_P x̃ − K_D J_P q̇:

        .. math:: \\frac{\\partial \\tau}{\\partial q}
                  = \\Big[\\frac{\\partial J_P^T}{\\partial q_k} f\\Big]_k - J_P^T K_P J_P
                  \\Big[+ \\frac{\\partial g}{\\partial q}\\Big], \\quad
                  \\frac{\\partial \\tau}{\\partial \\dot q} = -J_P^T K_D J_P, \\quad
                  \\frac{\\partial \\tau}{\\partial x_d} = J_P^T K_P
        """
        own = state.of(self.model)
        check_covered(self, own)
        J = own.J_P
        f = self.Kp @ own.task_error(reference.x) - self.Kd @ J @ own.dq
        tau_q = transpose_product(jacobian_derivatives(own), f) - J.T @ self.Kp @ J
        if self.gravity_compensation:
            model = self.model
            tau_q = tau_q + pin.computeGeneralizedGravityDerivatives(model.model, model.data, own.q)
        zero = np.zeros_like(J.T)
        return TorqueDerivatives(tau_q, -J.T @ self.Kd @ J, zero, (J.T @ self.Kp, zero, zero))

    def equilibrium(self, loop: Any) -> tuple[np.ndarray, str]:
        """x_e*: the springs' balance with gravity compensation (:func:`spring_equilibrium`);
        without, the first guess x_e* = x_d − K_P⁻¹ g_A, g_A = J_A^{T+} g at the start."""
        if self.gravity_compensation:
            return spring_equilibrium(self.Kp, loop)
        start = RobotState(loop.robot, loop.q_start)
        g_A = np.linalg.lstsq(start.task_jacobian(self.task).T, start.g, rcond=None)[0]
        return np.asarray(loop.set_point, float) - np.linalg.solve(self.Kp, g_A), (
            "Kp (x_d - x_e*) = g_A"
        )

    def _law(self) -> str:
        compensation = "g(q) + " if self.gravity_compensation else ""
        return f"tau = {compensation}J_A^T Kp (x_d - x_e) - J_A^T Kd J_A dq"

    def gains(self) -> dict[str, Any]:
        """The law's name and gains for the result's JSON."""
        out = {
            "law": self._law(),
            "task": self.task,
            "Kp": self.Kp,
            "Kd": self.Kd,
            "gravity_compensation": self.gravity_compensation,
        }
        return out if self.null_space is None else with_redundancy(out, self.null_space)


@dataclass(frozen=True, kw_only=True, eq=False)
class OperationalInverseDynamics:
    """Operational-space inverse dynamics control (report §10).

    .. math:: \\tau = B(q) J_A^{-1}(q) \\big(\\ddot x_d + K_D \\dot{\\tilde x}
              + K_P \\tilde x - \\dot J_A(q, \\dot q) \\dot q\\big) + n(q, \\dot q),
              \\qquad n = C \\dot q + F \\dot q + g

    With an exact model the error obeys  ẍ̃ + K_D ẋ̃ + K_P x̃ = 0: started on the reference,
    the end effector tracks it exactly up to the sampling of the digital controller.

    Attributes:
        model: the robot model of B, n, J_A and J̇_A q̇; its nv must equal the task dimension
            unless ``redundancy`` is given.
        Kp: K_P [1/s²], (m, m), symmetric positive semi-definite.
        Kd: K_D [1/s], (m, m).
        task: ``"position"`` or ``"pose"``.
        redundancy: None (J_A⁻¹, the report's law) or a
            :class:`~ppp_pin.control.redundancy.Redundancy`: J_A^# damped near singularities,
            and a null-space posture term for a redundant arm.
    """

    model: Robot
    Kp: Any
    Kd: Any
    task: str = "position"
    redundancy: Redundancy | None = None

    def __post_init__(self) -> None:
        set_up_task_law(self, "Kp", "Kd")

    def torque(self, state: RobotState, reference: TaskReference, *old: Any) -> np.ndarray:
        """τ (nv,) for the state (q, q̇) and the reference x_d, ẋ_d, ẍ_d (m,) each."""
        if not isinstance(state, RobotState):
            names = ("q", "dq", "x_d", "dx_d", "ddx_d")
            state, given = old_task_call(self, names, (state, reference, *old))
            reference = TaskReference(given["x_d"], given["dx_d"], given["ddx_d"])
        own = state.of(self.model)
        acceleration = tracking_acceleration(self, own, reference)
        return resolved_acceleration_torque(own, acceleration, self.task, self.redundancy)

    def torque_derivatives(self, state: RobotState, reference: TaskReference) -> TorqueDerivatives:
        """:func:`tracking_derivatives` (position task, no redundancy, q̇ = 0)."""
        return tracking_derivatives(self, state, reference, contact=False)

    def equilibrium(self, loop: Any) -> tuple[np.ndarray, str]:
        """x_e* = x_d (:func:`spring_equilibrium` with K_P against a plane, if any)."""
        return spring_equilibrium(self.Kp, loop)

    def error_dynamics(self) -> tuple[np.ndarray, np.ndarray, str]:
        """(K_P, K_D) of ẍ̃ + K_D ẋ̃ + K_P x̃ = 0 with the exact model, and its text."""
        return self.Kp, self.Kd, EXACT_ERROR_DYNAMICS

    def gains(self) -> dict[str, Any]:
        """The law's name and gains for the result's JSON."""
        out = {
            "law": "tau = B J_A^-1 (ddx_d + Kd (dx_d - dx_e) + Kp (x_d - x_e) - dJ_A dq) + n",
            "task": self.task,
            "Kp": self.Kp,
            "Kd": self.Kd,
        }
        return with_redundancy(out, self.redundancy)


class TaskTracking:
    """Binds a task-space law to a reference x_d(t); logs ``x_d``, ``dx_d``, ``ddx_d`` (a
    :class:`~ppp_pin.control.controller.Controller`).

    For a pose task (the law's ``task="pose"``) they are the position part [m, m/s, m/s²],
    (N, 3), and ``phi_d``, ``dphi_d``, ``ddphi_d`` the ZYZ angle part [rad, rad/s, rad/s²].

    Args:
        law: a law with ``torque(state, TaskReference)``; it reads the measured force from
            the state where it needs it (impedance).
        reference: x_d(t), with m components.
        feedforward, force_feedback: deprecated and ignored (every law gets the whole
            TaskReference, and the state carries h_e).
    """

    def __init__(
        self,
        law: Any,
        reference: Trajectory,
        feedforward: bool | None = None,
        force_feedback: bool | None = None,
    ) -> None:
        if feedforward is not None or force_feedback is not None:
            warnings.warn(
                "TaskTracking(feedforward=..., force_feedback=...) are deprecated and ignored: "
                "the law gets the whole TaskReference and the state's measured h_e",
                DeprecationWarning,
                stacklevel=2,
            )
        self.law = law
        self.reference = reference
        self.task = getattr(law, "task", "position")
        self._sampled: SampledReference | None = None
        self._reference_at: Any = None

    def reset(self, sample_times: np.ndarray) -> None:
        """Sample the reference at every time of the run."""
        size = task_dimension(self.task)
        self._sampled = SampledReference(self.reference, TaskReference, sample_times, size)
        self._reference_at = self._sampled.at

    def command(self, t: float, state: RobotState) -> np.ndarray:
        """τ of the law for the state at t [s]."""
        return self.law.torque(state, self._reference_at(t))

    def signals(self) -> dict[str, np.ndarray]:
        """x_d, ẋ_d, ẍ_d at every sample time (split into position and angles for a pose)."""
        x_d, dx_d, ddx_d = self._sampled.table  # type: ignore[union-attr]
        return split_pose_signals(self.task, {"x_d": x_d, "dx_d": dx_d, "ddx_d": ddx_d})
