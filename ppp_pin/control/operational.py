"""Operational-space motion control: PD with gravity compensation (§9), inverse dynamics (§10).

The task x is the end effector's position, ``task="position"`` (m = 3, the PPP's task: its
orientation is constant), or its pose with ZYZ Euler angles, ``task="pose"``
(m = 6, x = (p, φ), for a 6-DoF arm). J_A and J̇_A q̇ are :func:`ppp_pin.dynamics.task_jacobian`
and :func:`ppp_pin.dynamics.task_jacobian_dot_times_dq` of that task, so the laws never assume
the PPP's constant J_A, J̇_A q̇ = 0 or C = 0.

The task error is x̃ = x_d − x_e; for the pose task its orientation part is the ZYZ angle
difference φ_d − φ_e wrapped into (−π, π] (Siciliano §3.7.3, the analytical orientation
error), which is valid away from the representation singularity sin θ = 0.

The helpers here (:func:`task_pose`, :func:`task_error`, :func:`task_force`,
:func:`contact_torque`, :func:`resolved_acceleration_torque`) are shared with the interaction
laws of :mod:`ppp_pin.control.interaction`.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from ppp_pin import _validate, dynamics, kinematics
from ppp_pin._linalg import solve as _solve
from ppp_pin.control._binding import ReferenceBinding
from ppp_pin.control._binding import law_kernel as _kernel
from ppp_pin.control.gains import gain_matrix
from ppp_pin.control.redundancy import Redundancy
from ppp_pin.errors import DimensionError, InvalidArgumentError
from ppp_pin.robot import Robot
from ppp_pin.trajectory import Trajectory

__all__ = [
    "TASK_DIMENSIONS",
    "OperationalInverseDynamics",
    "OperationalPD",
    "TaskTracking",
    "contact_torque",
    "resolved_acceleration_torque",
    "task_dimension",
    "task_error",
    "task_force",
    "task_pose",
    "with_redundancy",
]

#: Dimension m of each end-effector task.
TASK_DIMENSIONS = {"position": 3, "pose": 6}

#: Where a pose task's 6-vector signal logs its last three components (ZYZ angles [rad] and
#: their rates, or moments [N m]); its first three stay under the signal's own name.
_ANGULAR_PART = {
    "x_d": "phi_d",
    "dx_d": "dphi_d",
    "ddx_d": "ddphi_d",
    "x_t": "phi_t",
    "f_d": "mu_d",
}


def _split_pose(task: str, signals: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """The signals to log: unchanged for the position task; for the pose task each 6-vector
    (or (N, 6)) signal of :data:`_ANGULAR_PART` becomes its position or force part [m, N]
    under its name and its orientation or moment part [rad, N m] under the other."""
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


def task_dimension(task: str) -> int:
    """m of ``task``: 3 for ``"position"``, 6 for ``"pose"``."""
    if task not in TASK_DIMENSIONS:
        raise InvalidArgumentError(f"task must be one of {tuple(TASK_DIMENSIONS)}, got {task!r}")
    return TASK_DIMENSIONS[task]


def task_pose(robot: Robot, q: Any, task: str = "position") -> np.ndarray:
    """x_e of the task, (m,): the end-effector position [m], then (pose) its ZYZ angles [rad]."""
    m = task_dimension(task)
    T_base_ee = kinematics.forward(robot, q)
    if m == 3:
        return T_base_ee[:3, 3].copy()
    return np.concatenate([T_base_ee[:3, 3], kinematics.euler_zyz(T_base_ee[:3, :3])])


def task_error(x_d: Any, x: Any, task: str = "position") -> np.ndarray:
    """x̃ = x_d − x, (m,); for the pose task the angle differences are wrapped into (−π, π]."""
    m = task_dimension(task)
    return _error(_validate.vector("x_d", x_d, m), _validate.vector("x", x, m), task)


def _error(x_d: np.ndarray, x: np.ndarray, task: str) -> np.ndarray:
    """:func:`task_error` of float vectors of the task's size, unvalidated."""
    error = x_d - x
    if task == "pose":
        error[3:] = -np.remainder(-error[3:] + np.pi, 2.0 * np.pi) + np.pi
    return error


#: The ``contact`` of a kinematics triple (x_e, J_A, contact) that the law computes itself.
_OWN: Any = object()

#: A kinematics triple's type: x_e (m,), J_A (m, nv), J_Pᵀ h_e (nv,) or None (h_e = 0) or _OWN.
Kinematics = tuple[np.ndarray, np.ndarray, Any]


def _kinematics(terms: dynamics._Terms, q: np.ndarray, task: str, given: Any) -> Kinematics:
    """``given`` (the simulator's x_e, J_P and J_Pᵀ h_e at q), else the law's own x_e, J_A."""
    if given is not None:
        return given
    x_e, J_A = _pose_and_jacobian(terms, q, task)
    return x_e, J_A, _OWN


def _pose_and_jacobian(
    terms: dynamics._Terms, q: np.ndarray, task: str
) -> tuple[np.ndarray, np.ndarray]:
    """x_e (:func:`task_pose`) and J_A (:func:`~ppp_pin.dynamics.task_jacobian`) at q."""
    if task == "position":
        J_A = terms.task_jacobian(q, task)
        return terms.placed_position(), J_A
    return terms.pose_and_jacobian(q)


def task_force(h_e: Any, task: str = "position") -> np.ndarray:
    """The task-space force h_A = T_Aᵀ [f; μ] of the measured end-effector force f = h_e, (m,).

    The environment pushes on the end-effector point only (μ = 0), so h_A = f for the
    position task and (f, 0, 0, 0) for the pose task.
    """
    m = task_dimension(task)
    force = _validate.vector("h_e", h_e, 3)
    return force if m == 3 else np.concatenate([force, np.zeros(3)])


def contact_torque(robot: Robot, q: Any, h_e: Any) -> np.ndarray:
    """J_Pᵀ(q) h_e, (nv,): the joint torques that balance the force h_e [N] at the end effector."""
    J_P = kinematics.geometric_jacobian(robot, q)[:3]
    return J_P.T.dot(_validate.vector("h_e", h_e, 3))


def _check_square(robot: Robot, task: str, law: str, redundancy: Redundancy | None = None) -> None:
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
    robot: Robot,
    q: np.ndarray,
    dq: np.ndarray,
    acceleration: np.ndarray,
    task: str = "position",
    h_e: np.ndarray | None = None,
    redundancy: Redundancy | None = None,
) -> np.ndarray:
    """τ = B(q) J_A⁻¹(q) (a − J̇_A q̇) + n(q, q̇) [+ J_Pᵀ h_e] for a task acceleration a.

    The inverse-dynamics core of report §10, 12, 13, 14 and 15 (y = J_A⁻¹ (a − J̇_A q̇),
    τ = B y + n + Jᵀ h_e), with n = C q̇ + F_v q̇ + g. Without ``redundancy`` J_A must be
    square (m = nv). With it, J_A⁻¹ becomes the dynamically consistent, singularity-damped
    inverse J_A^# and the null-space posture torque (I − J_Aᵀ J_A^{#T}) τ_0 is added
    (:mod:`ppp_pin.control.redundancy`): τ = B J_A^# (a − J̇_A q̇) + n + (I − J_Aᵀ J_A^{#T}) τ_0.
    """
    q = _validate.vector("q", q, robot.nq)
    dq = _validate.vector("dq", dq, robot.nv)
    acceleration = _validate.vector("acceleration", acceleration, task_dimension(task))
    h_e = None if h_e is None else _validate.vector("h_e", h_e, 3)
    terms = dynamics._Terms(robot)
    J_A = terms.task_jacobian(q, task)
    return _resolved_acceleration(terms, q, dq, acceleration, task, h_e, redundancy, J_A)


def _resolved_acceleration(
    terms: dynamics._Terms,
    q: np.ndarray,
    dq: np.ndarray,
    acceleration: np.ndarray,
    task: str,
    h_e: np.ndarray | None,
    redundancy: Redundancy | None,
    J_A: np.ndarray,
    contact: Any = _OWN,
) -> np.ndarray:
    """:func:`resolved_acceleration_torque`, unvalidated, with J_A (m, nv) at q given.

    The contact torque uses J_P = J_A[:3]: the position rows of J_A are those of the
    geometric Jacobian for both tasks. ``contact`` is J_Pᵀ h_e if the simulator computed it
    (None: h_e = 0), :data:`_OWN` to compute it here.
    """
    reduced = terms.reduced_acceleration(q, dq, acceleration, task)  # a − J̇_A q̇
    B = terms.mass_matrix(q)
    if redundancy is None:
        y = _solve(J_A, reduced)
        tau = B.dot(y) + terms.nonlinear_effects(q, dq)
    else:
        inverse = redundancy.inverse(J_A, B)
        y = inverse.J_sharp.dot(reduced)
        tau = B.dot(y) + terms.nonlinear_effects(q, dq)
        tau = tau + redundancy.null_space_torque(J_A, inverse, q, dq)
    if h_e is not None and contact is not None:
        tau = tau + (J_A[:3].T.dot(h_e) if contact is _OWN else contact)
    return tau


def _tracking_torque(
    law: Any,
    q: np.ndarray,
    dq: np.ndarray,
    x: np.ndarray,
    dx: np.ndarray,
    ddx: np.ndarray,
    h_e: np.ndarray | None,
    pose_and_jacobian: Kinematics | None,
) -> np.ndarray:
    """τ = B J_A⁻¹ (ẍ + K_D (ẋ − J_A q̇) + K_P (x − x_e) − J̇_A q̇) + n [+ J_Pᵀ h_e], unvalidated.

    The resolved-acceleration tracking law of a reference x, ẋ, ẍ (m,): x_d for
    :class:`OperationalInverseDynamics` (§10, h_e None), the compliant frame x_t for the
    admittance's motion loop (:class:`~ppp_pin.control.interaction.Admittance`, §13). ``law``
    gives ``_terms``, ``Kp``, ``Kd``, ``task`` and ``redundancy``; ``pose_and_jacobian``: x_e
    and J_A at q if already known.
    """
    terms: dynamics._Terms = law._terms
    x_e, J_A, contact = _kinematics(terms, q, law.task, pose_and_jacobian)
    error = _error(x, x_e, law.task)
    acceleration = ddx + law.Kd.dot(dx - J_A.dot(dq)) + law.Kp.dot(error)
    return _resolved_acceleration(
        terms, q, dq, acceleration, law.task, h_e, law.redundancy, J_A, contact
    )


def _shares_kinematics(law: Any, robot: Robot) -> bool:
    """Whether ``law``'s kernel may take x_e and J_A from the simulator's pass on ``robot``
    (``Controller.uses_kinematics``): a packaged law of the position task whose model is
    ``robot`` itself, so that its own pass would compute the same numbers."""
    return (
        getattr(law, "model", None) is robot
        and getattr(law, "task", None) == "position"
        and _kernel(law) == getattr(law, "_torque", None)
    )


def _reference(task: str, **vectors: Any) -> tuple[np.ndarray, ...]:
    """Each of ``vectors`` validated as a task vector (m,), in the order given."""
    return _validate.vectors(task_dimension(task), **vectors)


def _set_up(law: Any, *gains: str, mass: str | None = None) -> None:
    """A task-space law's construction, in this order: its model checked against its task
    (laws with a ``redundancy``: J_A square unless one is given), its inertia ``mass`` (positive
    definite, its inverse kept as ``_<mass>_inv``), its ``gains``, each a gain matrix of the
    task's size, and its per-step kernels ``_terms``."""
    m = task_dimension(law.task)
    if hasattr(law, "redundancy"):
        _check_square(law.model, law.task, type(law).__name__, law.redundancy)
    if mass is not None:
        matrix = gain_matrix(mass, getattr(law, mass), m, positive=True)
        inverse = np.linalg.inv(matrix)
        inverse.setflags(write=False)
        object.__setattr__(law, mass, matrix)
        object.__setattr__(law, f"_{mass}_inv", inverse)
    for name in gains:
        object.__setattr__(law, name, gain_matrix(name, getattr(law, name), m))
    object.__setattr__(law, "_terms", dynamics._Terms(law.model))


def _state(robot: Robot, q: Any, dq: Any) -> tuple[np.ndarray, np.ndarray]:
    """q (nq,) and q̇ (nv,) validated: the public ``torque`` methods' boundary."""
    return _validate.vector("q", q, robot.nq), _validate.vector("dq", dq, robot.nv)


@dataclass(frozen=True, kw_only=True, eq=False)
class OperationalPD:
    """Operational-space PD control with gravity compensation (report §9).

    .. math:: \\tau = g(q) + J_A^T(q) K_P \\tilde x - J_A^T(q) K_D J_A(q) \\dot q,
              \\qquad \\tilde x = x_d - x_e

    For a constant x_d the equilibrium is x_e = x_d (Siciliano §8.6.1). Without g(q)
    (``gravity_compensation=False``) it is K_P x̃ = g_A, i.e. x_e = x_d − K_P⁻¹ g_A: for the
    PPP the end effector settles g_A,z / K_P,z below x_d,z (report §9, third position plot).

    Attributes:
        model: the robot model the law uses for g(q) and J_A (may differ from the plant).
        Kp: stiffness K_P [N/m] (N m/rad on angles), (m, m), symmetric positive semi-definite.
        Kd: damping K_D [N s/m], (m, m).
        gravity_compensation: include g(q).
        task: ``"position"`` or ``"pose"`` (module docstring).
    """

    model: Robot
    Kp: Any
    Kd: Any
    gravity_compensation: bool = True
    task: str = "position"

    def __post_init__(self) -> None:
        _set_up(self, "Kp", "Kd")

    def torque(self, q: np.ndarray, dq: np.ndarray, x_d: np.ndarray) -> np.ndarray:
        """τ (nv,) for the state (q, q̇) and the set point x_d (m,)."""
        q, dq = _state(self.model, q, dq)
        return self._torque(q, dq, _validate.vector("x_d", x_d, task_dimension(self.task)))

    def _torque(
        self,
        q: np.ndarray,
        dq: np.ndarray,
        x_d: np.ndarray,
        *,
        pose_and_jacobian: Kinematics | None = None,
    ) -> np.ndarray:
        """:meth:`torque`, unvalidated (q, q̇, x_d float vectors of their sizes);
        ``pose_and_jacobian``: x_e and J_A at q if already known (:func:`_shares_kinematics`)."""
        terms: dynamics._Terms = self._terms  # type: ignore[attr-defined]
        x_e, J_A, _ = _kinematics(terms, q, self.task, pose_and_jacobian)
        error = _error(x_d, x_e, self.task)
        tau = J_A.T.dot(self.Kp.dot(error) - self.Kd.dot(J_A.dot(dq)))
        if self.gravity_compensation:
            tau = tau + terms.gravity(q)
        return tau

    def _law(self) -> str:
        compensation = "g(q) + " if self.gravity_compensation else ""
        return f"tau = {compensation}J_A^T Kp (x_d - x_e) - J_A^T Kd J_A dq"

    def gains(self) -> dict[str, Any]:
        """The law's name and gains for the result's JSON."""
        return {
            "law": self._law(),
            "task": self.task,
            "Kp": self.Kp,
            "Kd": self.Kd,
            "gravity_compensation": self.gravity_compensation,
        }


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
        _set_up(self, "Kp", "Kd")

    def torque(
        self,
        q: np.ndarray,
        dq: np.ndarray,
        x_d: np.ndarray,
        dx_d: np.ndarray,
        ddx_d: np.ndarray,
    ) -> np.ndarray:
        """τ (nv,) for the state (q, q̇) and the reference x_d, ẋ_d, ẍ_d (m,) each."""
        q, dq = _state(self.model, q, dq)
        x_d, dx_d, ddx_d = _reference(self.task, x_d=x_d, dx_d=dx_d, ddx_d=ddx_d)
        return self._torque(q, dq, x_d, dx_d, ddx_d)

    def _torque(
        self,
        q: np.ndarray,
        dq: np.ndarray,
        x_d: np.ndarray,
        dx_d: np.ndarray,
        ddx_d: np.ndarray,
        *,
        pose_and_jacobian: Kinematics | None = None,
    ) -> np.ndarray:
        """:meth:`torque`, unvalidated; ``pose_and_jacobian`` as :meth:`OperationalPD._torque`'s."""
        return _tracking_torque(self, q, dq, x_d, dx_d, ddx_d, None, pose_and_jacobian)

    def gains(self) -> dict[str, Any]:
        """The law's name and gains for the result's JSON."""
        out = {
            "law": "tau = B J_A^-1 (ddx_d + Kd (dx_d - dx_e) + Kp (x_d - x_e) - dJ_A dq) + n",
            "task": self.task,
            "Kp": self.Kp,
            "Kd": self.Kd,
        }
        return with_redundancy(out, self.redundancy)


@dataclass(frozen=True, eq=False)
class TaskTracking(ReferenceBinding):
    """Binds a task-space law to a reference x_d(t); logs ``x_d``, ``dx_d``, ``ddx_d``.

    For a pose task (the law's ``task="pose"``) they are the position part [m, m/s, m/s²],
    (3,) per sample, and ``phi_d``, ``dphi_d``, ``ddphi_d`` the ZYZ angle part [rad, rad/s,
    rad/s²].

    The law is called as ``torque(q, dq, x_d)``; with ``feedforward=True`` as
    ``torque(q, dq, x_d, dx_d, ddx_d)``; ``force_feedback=True`` appends the measured
    force h_e [N] (3,) as the last argument.
    """

    law: Any
    reference: Trajectory
    feedforward: bool = False
    force_feedback: bool = False

    def __call__(
        self, t: float, q: np.ndarray, dq: np.ndarray, h_e: np.ndarray
    ) -> tuple[np.ndarray, Mapping[str, np.ndarray]]:
        x_d, dx_d, ddx_d = self.reference(t)
        tau = self._torque(q, dq, h_e, x_d, dx_d, ddx_d)
        return tau, self._signals(x_d, dx_d, ddx_d)

    def uses_kinematics(self, robot: Robot) -> bool:
        """Whether ``command`` takes the simulator's x_e, J_P (``Controller.uses_kinematics``)."""
        return _shares_kinematics(self.law, robot)

    def command(
        self,
        t: float,
        q: np.ndarray,
        dq: np.ndarray,
        h_e: np.ndarray,
        kinematics: Kinematics | None = None,
    ) -> np.ndarray:
        """The torque of ``self(t, q, dq, h_e)``, without the signals (``Controller.command``)."""
        x_d, dx_d, ddx_d = self._reference_at(t)  # type: ignore[attr-defined]
        return self._torque(q, dq, h_e, x_d, dx_d, ddx_d, kinematics)

    def signals_at(self, t: np.ndarray) -> dict[str, np.ndarray]:
        """The signals ``self`` logs, at every time of ``t`` at once (the reference's)."""
        return self._signals(*self.reference.sample(t))

    def _signals(
        self, x_d: np.ndarray, dx_d: np.ndarray, ddx_d: np.ndarray
    ) -> dict[str, np.ndarray]:
        task = getattr(self.law, "task", "position")
        return _split_pose(task, {"x_d": x_d, "dx_d": dx_d, "ddx_d": ddx_d})

    def _torque(
        self,
        q: np.ndarray,
        dq: np.ndarray,
        h_e: np.ndarray,
        x_d: np.ndarray,
        dx_d: np.ndarray,
        ddx_d: np.ndarray,
        kinematics: Kinematics | None = None,
    ) -> np.ndarray:
        arguments = (x_d, dx_d, ddx_d) if self.feedforward else (x_d,)
        if self.force_feedback:
            arguments = (*arguments, h_e)
        if kinematics is None:
            return self._law_torque(q, dq, *arguments)  # type: ignore[attr-defined]
        return self._law_torque(q, dq, *arguments, pose_and_jacobian=kinematics)  # type: ignore[attr-defined]
