"""Interaction control against an elastic environment: report sections 11-15.

Compliance (§11), impedance (§12), admittance (§13) here; force control with an inner
position loop (§14) and parallel force/position control (§15) in :mod:`ppp_pin.control.force`
(re-exported here), after Siciliano et al., *Robotics*, ch. 9. Every law works on an
end-effector task of any dimension (``task="position"`` for the PPP, ``task="pose"`` with ZYZ
angles for a 6-DoF arm; see :mod:`ppp_pin.control.task`).

h_e [N] is the force the end effector exerts on the environment, measured by the sensor
(:mod:`ppp_pin.environment`: h_e = K (x_e − x_r) along the normal while in contact) and
carried by the robot state; h_A is its task-space form
(:func:`~ppp_pin.control.task.task_force`). The desired frame Σ_d is taken aligned with the
base frame (R_d = I), so the report's J_{A_d} is J_A and its x̃ = −(o^d_{d,e}, φ_{d,e}) is
x_d − x_e in base axes.

The laws are frozen; the two schemes with internal states — the compliant frame Σ_t of the
admittance (:class:`AdmittanceController`) and the integral of C_F (:class:`ForceController`)
— keep them in their controller object, which :func:`ppp_pin.sim.simulate` resets before a run
and advances once per sample; in a closed loop of :mod:`ppp_pin.analysis` they are states
(:class:`CompliantFrame`, :class:`ForceIntegrator`, the laws' ``loop_states``).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from ppp_pin import _validate
from ppp_pin.control.force import ForceControl, ForceController, ForceIntegrator
from ppp_pin.control.linear import (
    StateDerivatives,
    TorqueDerivatives,
    check_covered,
    resolved_derivatives,
)
from ppp_pin.control.operational import (
    OperationalPD,
    old_task_call,
    spring_equilibrium,
    tracking_acceleration,
    tracking_derivatives,
)
from ppp_pin.control.redundancy import Redundancy
from ppp_pin.control.references import SampledReference, TaskReference
from ppp_pin.control.task import (
    measured_force,
    resolved_acceleration_torque,
    set_up_task_law,
    split_pose_signals,
    task_dimension,
    with_redundancy,
)
from ppp_pin.robot import Robot
from ppp_pin.state import RobotState
from ppp_pin.trajectory import Trajectory

__all__ = [
    "Admittance",
    "AdmittanceController",
    "Compliance",
    "CompliantFrame",
    "ForceControl",
    "ForceController",
    "ForceIntegrator",
    "Impedance",
]


@dataclass(frozen=True, kw_only=True, eq=False)
class Compliance(OperationalPD):
    """Compliance control (report §11): the §9 PD with gravity compensation, in contact.

    .. math:: \\tau = g(q) + J_{A_d}^T(q, \\tilde x) \\big(K_P \\tilde x
              - K_D J_{A_d}(q, \\tilde x) \\dot q\\big)

    At equilibrium J_A^T K_P x̃ = J^T h_e, i.e. K_P x̃ = h_A (Siciliano eq. 9.8): along the
    contact normal the robot's stiffness K_P and the environment's K are springs in series,
    K_P (x_d − x_e) = K (x_e − x_r), so x_e = (K_P x_d + K x_r) / (K_P + K) for diagonal K_P;
    along the free directions x_e = x_d (any K_P: :func:`ppp_pin.environment.spring_balance`).

    Attributes: as :class:`~ppp_pin.control.operational.OperationalPD` (K_P [N/m] is the
    robot's active stiffness, K_D [N s/m]).
    """

    def _law(self) -> str:
        compensation = "g(q) + " if self.gravity_compensation else ""
        return f"tau = {compensation}J_Ad^T (Kp (x_d - x_e) - Kd J_Ad dq)  [compliance]"


@dataclass(frozen=True, kw_only=True, eq=False)
class Impedance:
    """Impedance control with the measured force (report §12, Siciliano eq. 9.28-9.30).

    .. math:: \\tau = B(q) y + n(q, \\dot q) + J^T(q) h_e, \\qquad
              y = J_A^{-1} M_d^{-1} \\big(M_d \\ddot x_d + K_D \\dot{\\tilde x}
              + K_P \\tilde x - M_d \\dot J_A \\dot q - h_A\\big)

    (the report's form with Σ_d aligned with the base: its M_d ḃ term is −M_d ẍ_d). The
    closed loop is the impedance M_d ẍ̃ + K_D ẋ̃ + K_P x̃ = h_A; at rest K_P (x_d − x_e) =
    K (x_e − x_r) along the contact normal, x_e = (K_P x_d + K x_r) / (K_P + K).

    Attributes:
        model: the robot model of B, n, J_A, J̇_A q̇; nv equal to the task dimension.
        Md: desired inertia M_d [kg], (m, m), symmetric positive definite.
        Kd: desired damping K_D [N s/m], (m, m).
        Kp: desired stiffness K_P [N/m], (m, m).
        task: ``"position"`` or ``"pose"``.
        redundancy: None (J_A⁻¹, the report's law) or a
            :class:`~ppp_pin.control.redundancy.Redundancy` (J_A^# damped near singularities,
            null-space posture term); then nv may exceed the task dimension.
    """

    model: Robot
    Md: Any
    Kd: Any
    Kp: Any
    task: str = "position"
    redundancy: Redundancy | None = None

    def __post_init__(self) -> None:
        set_up_task_law(self, "Kd", "Kp", mass="Md")

    def torque(self, state: RobotState, reference: TaskReference, *old: Any) -> np.ndarray:
        """τ (nv,) for the state (q, q̇ and the measured h_e) and the reference x_d, ẋ_d, ẍ_d."""
        if not isinstance(state, RobotState):
            names = ("q", "dq", "x_d", "dx_d", "ddx_d", "h_e")
            state, given = old_task_call(self, names, (state, reference, *old))
            reference = TaskReference(given["x_d"], given["dx_d"], given["ddx_d"])
        own = state.of(self.model)
        return resolved_acceleration_torque(
            own, self._acceleration(own, reference), self.task, self.redundancy, contact=True
        )

    def _acceleration(self, own: RobotState, reference: TaskReference) -> np.ndarray:
        """a = ẍ_d + M_d⁻¹ (K_D (ẋ_d − J_A q̇) + K_P x̃ − h_A), (m,)."""
        J_A = own.task_jacobian(self.task)
        impedance = (
            self.Kd.dot(reference.dx - J_A.dot(own.dq))
            + self.Kp.dot(own.task_error(reference.x, self.task))
            - measured_force(own, self.task)
        )
        return reference.ddx + self.Md_inv.dot(impedance)  # type: ignore[attr-defined]

    def torque_derivatives(self, state: RobotState, reference: TaskReference) -> TorqueDerivatives:
        """:func:`~ppp_pin.control.linear.resolved_derivatives` of a: ∂a/∂q = −M_d⁻¹ K_P J_P,
        ∂a/∂q̇ = −M_d⁻¹ K_D J_P, ∂a/∂h_e = −M_d⁻¹, ∂a/∂(x, ẋ, ẍ) = (M_d⁻¹ K_P, M_d⁻¹ K_D, I)."""
        own = state.of(self.model)
        check_covered(self, own)
        J, Md_inv = own.J_P, self.Md_inv  # type: ignore[attr-defined]
        partials = (-Md_inv @ self.Kp @ J, -Md_inv @ self.Kd @ J, -Md_inv)
        on_reference = (Md_inv @ self.Kp, Md_inv @ self.Kd, np.eye(3))
        a = self._acceleration(own, reference)
        return resolved_derivatives(own, a, *partials, on_reference, contact=True)

    def equilibrium(self, loop: Any) -> tuple[np.ndarray, str]:
        """x_e* (:func:`~ppp_pin.control.operational.spring_equilibrium` with K_P)."""
        return spring_equilibrium(self.Kp, loop)

    def error_dynamics(self) -> tuple[np.ndarray, np.ndarray, str]:
        """(M_d⁻¹ K_P, M_d⁻¹ K_D) of M_d ë + K_D ė + K_P e = h_A (exact model), and its text."""
        Md_inv, equation = self.Md_inv, "Md e'' + Kd e' + Kp e = h_A, e = x_d - x_e (exact model)"
        return Md_inv @ self.Kp, Md_inv @ self.Kd, equation  # type: ignore[attr-defined]

    def gains(self) -> dict[str, Any]:
        """The law's name and gains for the result's JSON."""
        out = {
            "law": "tau = B y + n + J^T h_e, y = J_A^-1 Md^-1 (Md ddx_d + Kd (dx_d - dx_e)"
            " + Kp (x_d - x_e) - Md dJ_A dq - h_A)",
            "task": self.task,
            "Md": self.Md,
            "Kd": self.Kd,
            "Kp": self.Kp,
        }
        return with_redundancy(out, self.redundancy)


@dataclass(frozen=True, kw_only=True, eq=False)
class Admittance:
    """Admittance control (report §13, Siciliano §9.4): a compliant frame Σ_t and a motion loop.

    .. math:: M_t \\ddot{\\tilde z} + K_{Dt} \\dot{\\tilde z} + K_{Pt} \\tilde z = h_A,
              \\qquad \\tilde z = x_d - x_t

    .. math:: \\tau = B(q) y + C(q, \\dot q) \\dot q + g(q) + J^T(q) h_e, \\qquad
              y = J_A^{-1} \\big(\\ddot x_t + K_D \\dot{\\tilde x}_t + K_P \\tilde x_t
              - \\dot J_A \\dot q\\big), \\quad \\tilde x_t = x_t - x_e

    The inner loop makes x_e follow x_t (ẍ̃_t + K_D ẋ̃_t + K_P x̃_t = 0 with an exact model), so
    the interaction is set by the compliant frame alone: at rest x_t = x_e and
    K_Pt (x_d − x_e) = K (x_e − x_r) along the normal, x_e = (K_Pt x_d + K x_r)/(K_Pt + K).

    Attributes:
        model: the robot model; nv equal to the task dimension.
        Mt: inertia of the compliant frame M_t [kg], (m, m), positive definite.
        Kdt: its damping K_Dt [N s/m]; Kpt: its stiffness K_Pt [N/m], (m, m).
        Kp: motion-loop gain K_P [1/s²]; Kd: K_D [1/s], (m, m).
        task: ``"position"`` or ``"pose"``.
        redundancy: None (J_A⁻¹, the report's law) or a
            :class:`~ppp_pin.control.redundancy.Redundancy` (J_A^# damped near singularities,
            null-space posture term); then nv may exceed the task dimension.
    """

    model: Robot
    Mt: Any
    Kdt: Any
    Kpt: Any
    Kp: Any
    Kd: Any
    task: str = "position"
    redundancy: Redundancy | None = None

    def __post_init__(self) -> None:
        set_up_task_law(self, "Kdt", "Kpt", "Kp", "Kd", mass="Mt")

    def compliant_frame_acceleration(self, z: Any, dz: Any, h_A: Any) -> np.ndarray:
        """z̈̃ = M_t⁻¹ (h_A − K_Dt ż̃ − K_Pt z̃), (m,), for z̃ = x_d − x_t [m] and h_A [N]."""
        m = task_dimension(self.task)
        z, dz, h_A = (_validate.vector(name, value, m) for name, value in (
            ("z", z), ("dz", dz), ("h_A", h_A)))
        return self.Mt_inv.dot(h_A - self.Kdt.dot(dz) - self.Kpt.dot(z))  # type: ignore[attr-defined]

    def torque(self, state: RobotState, reference: TaskReference, *old: Any) -> np.ndarray:
        """τ (nv,) tracking the compliant frame x_t, ẋ_t, ẍ_t (``reference``, m each), with the
        state's measured h_e."""
        if not isinstance(state, RobotState):
            names = ("q", "dq", "x_t", "dx_t", "ddx_t", "h_e")
            state, given = old_task_call(self, names, (state, reference, *old))
            reference = TaskReference(given["x_t"], given["dx_t"], given["ddx_t"])
        own = state.of(self.model)
        acceleration = tracking_acceleration(self, own, reference)
        return resolved_acceleration_torque(
            own, acceleration, self.task, self.redundancy, contact=True
        )

    def torque_derivatives(self, state: RobotState, reference: TaskReference) -> TorqueDerivatives:
        """:func:`~ppp_pin.control.operational.tracking_derivatives` with the contact torque."""
        return tracking_derivatives(self, state, reference, contact=True)

    def equilibrium(self, loop: Any) -> tuple[np.ndarray, str]:
        """x_e* (:func:`~ppp_pin.control.operational.spring_equilibrium` with K_Pt)."""
        return spring_equilibrium(self.Kpt, loop)

    def loop_states(self, loop: Any) -> CompliantFrame:
        """The compliant frame Σ_t as states of ``loop`` (:class:`CompliantFrame`)."""
        return CompliantFrame(self, loop)

    def gains(self) -> dict[str, Any]:
        """The law's name and gains for the result's JSON."""
        out = {
            "law": "Mt ddz + Kdt dz + Kpt z = h_A (z = x_d - x_t); tau = B y + C dq + g + J^T h_e,"
            " y = J_A^-1 (ddx_t + Kd (dx_t - dx_e) + Kp (x_t - x_e) - dJ_A dq)",
            "task": self.task,
            "Mt": self.Mt,
            "Kdt": self.Kdt,
            "Kpt": self.Kpt,
            "Kp": self.Kp,
            "Kd": self.Kd,
        }
        return with_redundancy(out, self.redundancy)


class AdmittanceController:
    """Binds :class:`Admittance` to x_d(t) and integrates the compliant frame Σ_t per sample.

    State: z̃ = x_d − x_t and ż̃, zero at the start (Σ_t starts on Σ_d), advanced between
    samples by semi-implicit Euler with the force measured at the previous sample. Logs
    ``x_d``, ``dx_d``, ``ddx_d`` and ``x_t`` (for a pose task their position parts, and the
    angle parts as ``phi_d``, ``dphi_d``, ``ddphi_d``, ``phi_t``).
    """

    def __init__(self, law: Admittance, reference: Trajectory) -> None:
        self.law = law
        self.reference = reference
        self.reset(np.zeros(0))

    def reset(self, sample_times: np.ndarray) -> None:
        """Σ_t back on Σ_d, at rest; the reference sampled at every time of the run."""
        m = task_dimension(self.law.task)
        self._z = np.zeros(m)
        self._dz = np.zeros(m)
        self._ddz = np.zeros(m)
        self._t: float | None = None
        self._x_t: list[np.ndarray] = []
        self._sampled = SampledReference(self.reference, TaskReference, sample_times, m)

    def command(self, t: float, state: RobotState) -> np.ndarray:
        """Σ_t advanced to t [s] with the force of the previous sample, then τ tracking x_t."""
        law = self.law
        if self._t is not None:
            step = t - self._t
            self._dz = self._dz + step * self._ddz
            self._z = self._z + step * self._dz
        self._ddz = law.compliant_frame_acceleration(
            self._z, self._dz, measured_force(state, law.task)
        )
        self._t = t
        x_d, dx_d, ddx_d = self._sampled.at(t)
        x_t = x_d - self._z
        self._x_t.append(x_t)
        compliant_frame = TaskReference._make((x_t, dx_d - self._dz, ddx_d - self._ddz))
        return law.torque(state, compliant_frame)

    def signals(self) -> dict[str, np.ndarray]:
        """x_d, ẋ_d, ẍ_d and x_t, (N, m) each, of the samples run since reset."""
        x_d, dx_d, ddx_d = self._sampled.table
        x_t = np.array(self._x_t, dtype=float).reshape(len(self._x_t), -1)
        signals = {"x_d": x_d, "dx_d": dx_d, "ddx_d": ddx_d, "x_t": x_t}
        return split_pose_signals(self.law.task, signals)


# --- the internal states in a closed loop (ppp_pin.analysis) --------------------------------


class CompliantFrame:
    """The admittance's compliant frame Σ_t as states of a closed loop ``loop`` (its
    ``set_point`` x_d [m]): c = (z̃, ż̃) [m, m/s], z̃ = x_d − x_t, with the measured h_A [N]

    .. math:: \\dot c = \\big(\\dot{\\tilde z},\\; M_t^{-1}(h_A - K_{Dt} \\dot{\\tilde z}
              - K_{Pt} \\tilde z)\\big), \\qquad (x_t, \\dot x_t, \\ddot x_t)
              = (x_d - \\tilde z, -\\dot{\\tilde z}, -\\ddot{\\tilde z})

    as :class:`AdmittanceController` runs it; at rest c* = (x_d − x_e*, 0). ``position`` marks
    z̃ (integrated with the new ż̃ in a step), ``rest`` marks ż̃ (zero at rest). The methods
    (``reference``, ``rate``, ``equilibrium``, ``derivatives``: :class:`StateDerivatives`) are
    those :class:`~ppp_pin.analysis.ClosedLoop` calls.
    """

    def __init__(self, law: Admittance, loop: Any) -> None:
        self.law, self.loop = law, loop
        self.m = m = task_dimension(law.task)
        self.size = 2 * m
        self.names = [f"z{i}" for i in range(m)] + [f"dz{i}" for i in range(m)]
        self.position = np.arange(2 * m) < m
        self.rest = ~self.position

    def reference(self, h_A: np.ndarray, c: np.ndarray) -> TaskReference:
        """x_t, ẋ_t, ẍ_t for the states c and the measured h_A [N] (m,)."""
        z, dz = c[: self.m], c[self.m :]
        ddz = self.law.compliant_frame_acceleration(z, dz, h_A)
        return TaskReference(self.loop.set_point - z, -dz, -ddz)

    def rate(self, h_A: np.ndarray, c: np.ndarray) -> np.ndarray:
        z, dz = c[: self.m], c[self.m :]
        return np.concatenate([dz, self.law.compliant_frame_acceleration(z, dz, h_A)])

    def equilibrium(self, x_e: np.ndarray) -> np.ndarray:
        """c* = (x_d − x_e*, 0): Σ_t on the end effector at rest."""
        return np.concatenate([self.loop.set_point - x_e, np.zeros(self.m)])

    def derivatives(self) -> StateDerivatives:
        law, m = self.law, self.m
        Mt_inv = law.Mt_inv  # type: ignore[attr-defined]
        eye, zero = np.eye(m), np.zeros((m, m))
        stiffness, damping = Mt_inv @ law.Kpt, Mt_inv @ law.Kdt
        return StateDerivatives(
            (np.hstack([-eye, zero]), np.hstack([zero, -eye]), np.hstack([stiffness, damping])),
            (zero, zero, -Mt_inv),
            np.block([[zero, eye], [-stiffness, -damping]]),
            np.vstack([zero, Mt_inv]),
        )
