"""Interaction control against an elastic environment: report sections 11-15.

Compliance (§11), impedance (§12), admittance (§13), force control with an inner position
loop (§14) and parallel force/position control (§15), after Siciliano et al., *Robotics*,
ch. 9. Every law works on an end-effector task of any dimension (``task="position"`` for the
PPP, ``task="pose"`` with ZYZ angles for a 6-DoF arm; see :mod:`ppp_pin.control.operational`).

h_e [N] is the force the end effector exerts on the environment, measured by the sensor
(:mod:`ppp_pin.environment`: h_e = K (x_e − x_r) along the normal while in contact); h_A is
its task-space form (:func:`~ppp_pin.control.operational.task_force`). The desired frame Σ_d
is taken aligned with the base frame (R_d = I), so the report's J_{A_d} is J_A and its
x̃ = −(o^d_{d,e}, φ_{d,e}) is x_d − x_e in base axes.

The laws are frozen; the two schemes with internal states — the compliant frame Σ_t of the
admittance (:class:`AdmittanceController`) and the integral of C_F (:class:`ForceController`)
— keep them in their controller object, which :func:`ppp_pin.sim.simulate` resets before a run
and advances once per sample.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from ppp_pin import _validate, dynamics
from ppp_pin.control.operational import (
    Kinematics,
    OperationalPD,
    _error,
    _kernel,
    _kinematics,
    _reference,
    _resolved_acceleration,
    _set_up,
    _shares_kinematics,
    _split_pose,
    _state,
    _tracking_torque,
    task_dimension,
    task_error,
    task_force,
    task_pose,
    with_redundancy,
)
from ppp_pin.control.redundancy import Redundancy
from ppp_pin.errors import DimensionError, InvalidArgumentError
from ppp_pin.robot import Robot
from ppp_pin.trajectory import Trajectory

__all__ = [
    "Admittance",
    "AdmittanceController",
    "Compliance",
    "ForceControl",
    "ForceController",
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
    along the free directions x_e = x_d.

    Attributes: as :class:`~ppp_pin.control.operational.OperationalPD` (K_P [N/m] is the
    robot's active stiffness, K_D [N s/m]).
    """

    def _law(self) -> str:
        compensation = "g(q) + " if self.gravity_compensation else ""
        return f"tau = {compensation}J_Ad^T (Kp (x_d - x_e) - Kd J_Ad dq)  [compliance]"


def _force(h_e: np.ndarray, task: str) -> np.ndarray:
    """:func:`~ppp_pin.control.operational.task_force` of a valid h_e (3,), unvalidated."""
    return h_e if task == "position" else np.concatenate([h_e, np.zeros(3)])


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
        _set_up(self, "Kd", "Kp", mass="Md")

    def torque(
        self,
        q: np.ndarray,
        dq: np.ndarray,
        x_d: np.ndarray,
        dx_d: np.ndarray,
        ddx_d: np.ndarray,
        h_e: np.ndarray,
    ) -> np.ndarray:
        """τ (nv,) for the state, the reference x_d, ẋ_d, ẍ_d (m,) and the measured h_e (3,)."""
        q, dq = _state(self.model, q, dq)
        x_d, dx_d, ddx_d = _reference(self.task, x_d=x_d, dx_d=dx_d, ddx_d=ddx_d)
        return self._torque(q, dq, x_d, dx_d, ddx_d, _validate.vector("h_e", h_e, 3))

    def _torque(
        self,
        q: np.ndarray,
        dq: np.ndarray,
        x_d: np.ndarray,
        dx_d: np.ndarray,
        ddx_d: np.ndarray,
        h_e: np.ndarray,
        *,
        pose_and_jacobian: Kinematics | None = None,
    ) -> np.ndarray:
        """:meth:`torque`, unvalidated; ``pose_and_jacobian``: x_e and J_A at q if already known."""
        terms: dynamics._Terms = self._terms  # type: ignore[attr-defined]
        x_e, J_A, contact = _kinematics(terms, q, self.task, pose_and_jacobian)
        error = _error(x_d, x_e, self.task)
        impedance = self.Kd.dot(dx_d - J_A.dot(dq)) + self.Kp.dot(error) - _force(h_e, self.task)
        acceleration = ddx_d + self._Md_inv.dot(impedance)  # type: ignore[attr-defined]
        return _resolved_acceleration(
            terms, q, dq, acceleration, self.task, h_e, self.redundancy, J_A, contact
        )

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
        _set_up(self, "Kdt", "Kpt", "Kp", "Kd", mass="Mt")

    def compliant_frame_acceleration(
        self, z: np.ndarray, dz: np.ndarray, h_A: np.ndarray
    ) -> np.ndarray:
        """z̈̃ = M_t⁻¹ (h_A − K_Dt ż̃ − K_Pt z̃), (m,), for z̃ = x_d − x_t [m] and h_A [N]."""
        z, dz, h_A = _reference(self.task, z=z, dz=dz, h_A=h_A)
        return self._compliant_frame_acceleration(z, dz, h_A)

    def _compliant_frame_acceleration(
        self, z: np.ndarray, dz: np.ndarray, h_A: np.ndarray
    ) -> np.ndarray:
        """:meth:`compliant_frame_acceleration`, unvalidated."""
        return self._Mt_inv.dot(h_A - self.Kdt.dot(dz) - self.Kpt.dot(z))  # type: ignore[attr-defined]

    def torque(
        self,
        q: np.ndarray,
        dq: np.ndarray,
        x_t: np.ndarray,
        dx_t: np.ndarray,
        ddx_t: np.ndarray,
        h_e: np.ndarray,
    ) -> np.ndarray:
        """τ (nv,) tracking the compliant frame x_t, ẋ_t, ẍ_t (m,), with the measured h_e (3,)."""
        q, dq = _state(self.model, q, dq)
        x_t, dx_t, ddx_t = _reference(self.task, x_t=x_t, dx_t=dx_t, ddx_t=ddx_t)
        return self._torque(q, dq, x_t, dx_t, ddx_t, _validate.vector("h_e", h_e, 3))

    def _torque(
        self,
        q: np.ndarray,
        dq: np.ndarray,
        x_t: np.ndarray,
        dx_t: np.ndarray,
        ddx_t: np.ndarray,
        h_e: np.ndarray,
        *,
        pose_and_jacobian: Kinematics | None = None,
    ) -> np.ndarray:
        """:meth:`torque`, unvalidated; ``pose_and_jacobian``: x_e and J_A at q if already known."""
        return _tracking_torque(self, q, dq, x_t, dx_t, ddx_t, h_e, pose_and_jacobian)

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
    angle parts as ``phi_d``, ``dphi_d``, ``ddphi_d``, ``phi_t``). Implements the optional
    ``prepare``, ``command`` and ``signals_at`` of :class:`~ppp_pin.sim.Controller`:
    ``signals_at`` gives the x_t of the samples ``command`` has run since ``reset()``.
    """

    def __init__(self, law: Admittance, reference: Trajectory) -> None:
        self.law = law
        self.reference = reference
        self.reset()

    def reset(self) -> None:
        """Σ_t back on Σ_d, at rest."""
        m = task_dimension(self.law.task)
        self._z = np.zeros(m)
        self._dz = np.zeros(m)
        self._ddz = np.zeros(m)
        self._t: float | None = None
        self._x_t: list[np.ndarray] = []
        self._reference_at = self.reference._shared
        self._law_torque = _kernel(self.law)
        self._frame_acceleration = _kernel(self.law, "compliant_frame_acceleration")

    def prepare(self, t: np.ndarray) -> None:
        """Tabulate the reference at the run's sample times ``t`` (``Controller.prepare``)."""
        self._reference_at = self.reference._tabulated(t)

    def __call__(
        self, t: float, q: np.ndarray, dq: np.ndarray, h_e: np.ndarray
    ) -> tuple[np.ndarray, Mapping[str, np.ndarray]]:
        x_d, dx_d, ddx_d = self.reference(t)
        tau, x_t = self._advance(t, q, dq, h_e, x_d, dx_d, ddx_d)
        signals = {"x_d": x_d, "dx_d": dx_d, "ddx_d": ddx_d, "x_t": x_t}
        return tau, _split_pose(self.law.task, signals)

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
        """The torque of ``self(t, q, dq, h_e)`` (same state update); x_t kept for the log."""
        x_d, dx_d, ddx_d = self._reference_at(t)
        tau, x_t = self._advance(t, q, dq, h_e, x_d, dx_d, ddx_d, kinematics)
        self._x_t.append(x_t)
        return tau

    def signals_at(self, t: np.ndarray) -> dict[str, np.ndarray]:
        """The signals ``self`` logs at the times ``t`` of the samples run by ``command``."""
        x_d, dx_d, ddx_d = self.reference.sample(t)
        x_t = np.array(self._x_t, dtype=float).reshape(len(self._x_t), -1)
        signals = {"x_d": x_d, "dx_d": dx_d, "ddx_d": ddx_d, "x_t": x_t}
        return _split_pose(self.law.task, signals)

    def _advance(
        self,
        t: float,
        q: np.ndarray,
        dq: np.ndarray,
        h_e: np.ndarray,
        x_d: np.ndarray,
        dx_d: np.ndarray,
        ddx_d: np.ndarray,
        kinematics: Kinematics | None = None,
    ) -> tuple[np.ndarray, np.ndarray]:
        """Σ_t advanced to t, then τ and x_t at t (``kinematics``: x_e, J_A at q, if known)."""
        if self._t is not None:
            step = t - self._t
            self._dz = self._dz + step * self._ddz
            self._z = self._z + step * self._dz
        self._ddz = self._frame_acceleration(self._z, self._dz, _force(h_e, self.law.task))
        self._t = t
        x_t, dx_t, ddx_t = x_d - self._z, dx_d - self._dz, ddx_d - self._ddz
        if kinematics is None:
            return self._law_torque(q, dq, x_t, dx_t, ddx_t, h_e), x_t
        tau = self._law_torque(q, dq, x_t, dx_t, ddx_t, h_e, pose_and_jacobian=kinematics)
        return tau, x_t


@dataclass(frozen=True, kw_only=True, eq=False)
class ForceControl:
    """Force control with an inner position loop (report §14) and parallel force/position (§15).

    .. math:: \\tau = B(q) y + C(q, \\dot q) \\dot q + g(q) + J^T(q) h_e, \\qquad
              y = J_A^{-1} M_d^{-1} \\big(-K_D \\dot x_e + K_P (x_F [+ x_d] - x_e)
              - M_d \\dot J_A \\dot q\\big)

    .. math:: x_F = C_F (f_d - f_e), \\qquad C_F(s) = K_F + K_I / s, \\qquad f_e = h_A

    ``parallel=False`` is §14 (no x_d); ``parallel=True`` adds x_d in the position loop (§15).
    The integral action makes f_e = f_d at steady state, hence with f_e = K (x_e − x_r):
    K x_e = K x_r + f_d (figure 31) and x_e = x_d + C_F (K (x_r − x_e) + f_d) (figure 35);
    along the directions where the environment gives no force, x_F holds the integrator's
    state and x_e goes to x_F (§14) or x_d + x_F (§15).

    In contact (one axis, inner loop exact, M_d = m) the characteristic polynomial is
    m s³ + K_D s² + K_P (1 + K_F K) s + K_P K_I K: stable iff K_I < K_D (1 + K_F K)/(m K).

    Attributes:
        model: the robot model; nv equal to the task dimension.
        Md: M_d [kg], (m, m), positive definite. Kd: K_D [N s/m]. Kp: K_P [N/m].
        Kf: proportional force gain K_F [m/N]; Ki: integral force gain K_I [m/(N s)], (m, m).
        parallel: add x_d to the position loop (§15).
        task: ``"position"`` or ``"pose"``.
        redundancy: None (J_A⁻¹, the report's law) or a
            :class:`~ppp_pin.control.redundancy.Redundancy` (J_A^# damped near singularities,
            null-space posture term); then nv may exceed the task dimension.
    """

    model: Robot
    Md: Any
    Kd: Any
    Kp: Any
    Kf: Any
    Ki: Any
    parallel: bool = False
    task: str = "position"
    redundancy: Redundancy | None = None

    def __post_init__(self) -> None:
        _set_up(self, "Kd", "Kp", "Kf", "Ki", mass="Md")

    def force_error(self, f_d: np.ndarray, h_e: np.ndarray) -> np.ndarray:
        """f_d − f_e [N], (m,), f_e the task-space form of the measured h_e (3,)."""
        m = task_dimension(self.task)
        return _validate.vector("f_d", f_d, m) - task_force(h_e, self.task)

    def position_reference(self, force_error: np.ndarray, x_I: np.ndarray) -> np.ndarray:
        """x_F = K_F (f_d − f_e) + x_I [m], (m,), with x_I the state of K_I / s."""
        force_error, x_I = _reference(self.task, force_error=force_error, x_I=x_I)
        return self._position_reference(force_error, x_I)

    def _position_reference(self, force_error: np.ndarray, x_I: np.ndarray) -> np.ndarray:
        """:meth:`position_reference`, unvalidated."""
        return self.Kf.dot(force_error) + x_I

    def integral_rate(self, force_error: np.ndarray) -> np.ndarray:
        """ẋ_I = K_I (f_d − f_e) [m/s], (m,)."""
        (force_error,) = _reference(self.task, force_error=force_error)
        return self._integral_rate(force_error)

    def _integral_rate(self, force_error: np.ndarray) -> np.ndarray:
        """:meth:`integral_rate`, unvalidated."""
        return self.Ki.dot(force_error)

    def torque(
        self,
        q: np.ndarray,
        dq: np.ndarray,
        h_e: np.ndarray,
        x_F: np.ndarray,
        x_d: np.ndarray | None = None,
    ) -> np.ndarray:
        """τ (nv,) for the state, the measured h_e (3,), x_F and (parallel) x_d (m,)."""
        if self.parallel == (x_d is None):
            need = "needs x_d" if self.parallel else "takes no x_d (set parallel=True)"
            raise InvalidArgumentError(f"{type(self).__name__}(parallel={self.parallel}) {need}")
        q, dq = _state(self.model, q, dq)
        m = task_dimension(self.task)
        x_F = _validate.vector("x_F", x_F, m)
        x_d = None if x_d is None else _validate.vector("x_d", x_d, m)
        return self._torque(q, dq, _validate.vector("h_e", h_e, 3), x_F, x_d)

    def _torque(
        self,
        q: np.ndarray,
        dq: np.ndarray,
        h_e: np.ndarray,
        x_F: np.ndarray,
        x_d: np.ndarray | None = None,
        *,
        pose_and_jacobian: Kinematics | None = None,
    ) -> np.ndarray:
        """:meth:`torque`, unvalidated (x_d given exactly when ``parallel``); ``pose_and_jacobian``:
        x_e and J_A at q if already known."""
        terms: dynamics._Terms = self._terms  # type: ignore[attr-defined]
        x_e, J_A, contact = _kinematics(terms, q, self.task, pose_and_jacobian)
        target = x_F if x_d is None else x_d + x_F
        error = _error(target, x_e, self.task)
        acceleration = self._Md_inv.dot(self.Kp.dot(error) - self.Kd.dot(J_A.dot(dq)))  # type: ignore[attr-defined]
        return _resolved_acceleration(
            terms, q, dq, acceleration, self.task, h_e, self.redundancy, J_A, contact
        )

    def gains(self) -> dict[str, Any]:
        """The law's name and gains for the result's JSON."""
        reference = "x_F + x_d" if self.parallel else "x_F"
        return {
            "law": f"tau = B y + C dq + g + J^T h_e, y = J_A^-1 Md^-1 (-Kd dx_e + Kp ({reference}"
            " - x_e) - Md dJ_A dq), x_F = (Kf + Ki/s)(f_d - f_e)",
            "task": self.task,
            "parallel": self.parallel,
            "Md": self.Md,
            "Kd": self.Kd,
            "Kp": self.Kp,
            "Kf": self.Kf,
            "Ki": self.Ki,
        }


class ForceController:
    """Binds :class:`ForceControl` to f_d(t) (and, parallel, x_d(t)); integrates C_F's state.

    The integrator's output x_I [m] starts at ``x_I0``; None chooses the bumpless start
    x_I(0) = x_e(0) − x_d(0) − K_F (f_d(0) − f_e(0)), so that the position loop's reference
    equals the end-effector pose at t = 0: no initial torque jump, and along directions where
    f_d − f_e stays zero the end effector holds its initial pose. x_I is advanced between
    samples by forward Euler. Logs ``f_d``, ``x_F`` and, parallel, ``x_d``, ``dx_d``, ``ddx_d``;
    for a pose task ``f_d`` is the force part [N], ``mu_d`` the moment part [N m] and the x_d
    signals are split as :class:`~ppp_pin.control.operational.TaskTracking`'s (``x_F`` keeps
    all m components).
    Implements the optional ``prepare``, ``command`` and ``signals_at`` of
    :class:`~ppp_pin.sim.Controller` (``signals_at``: the x_F of the samples run since
    ``reset()``).
    """

    def __init__(
        self,
        law: ForceControl,
        f_d: Trajectory,
        x_d: Trajectory | None = None,
        x_I0: Any | None = None,
    ) -> None:
        if law.parallel == (x_d is None):
            raise InvalidArgumentError(
                f"ForceControl(parallel={law.parallel}) "
                + ("needs an x_d reference" if law.parallel else "takes no x_d reference")
            )
        m = task_dimension(law.task)
        for name, reference in (("f_d", f_d), ("x_d", x_d)):
            dim = getattr(reference, "dim", m)
            if reference is not None and dim != m:
                raise DimensionError(
                    f"the {name} reference has {dim} components; task {law.task!r} needs {m}"
                )
        self.law = law
        self.f_d = f_d
        self.x_d = x_d
        self.x_I0 = None if x_I0 is None else _validate.vector("x_I0", x_I0, m)
        self.reset()

    def reset(self) -> None:
        """The integrator back to its initial state (set at the first sample)."""
        self._x_I: np.ndarray | None = None
        self._rate: np.ndarray | None = None
        self._t: float | None = None
        self._x_F: list[np.ndarray] = []
        self._f_d_at = self.f_d._shared
        self._x_d_at = None if self.x_d is None else self.x_d._shared
        self._law_torque = _kernel(self.law)
        self._position_reference = _kernel(self.law, "position_reference")
        self._integral_rate = _kernel(self.law, "integral_rate")

    def prepare(self, t: np.ndarray) -> None:
        """Tabulate the references at the run's sample times ``t`` (``Controller.prepare``)."""
        self._f_d_at = self.f_d._tabulated(t)
        self._x_d_at = None if self.x_d is None else self.x_d._tabulated(t)

    def __call__(
        self, t: float, q: np.ndarray, dq: np.ndarray, h_e: np.ndarray
    ) -> tuple[np.ndarray, Mapping[str, np.ndarray]]:
        f_d = self.f_d(t)[0]
        signals: dict[str, np.ndarray] = {"f_d": f_d}
        x_d = None
        if self.x_d is not None:
            x_d, dx_d, ddx_d = self.x_d(t)
            signals.update({"x_d": x_d, "dx_d": dx_d, "ddx_d": ddx_d})
        tau, signals["x_F"] = self._advance(t, q, dq, h_e, f_d, x_d)
        return tau, _split_pose(self.law.task, signals)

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
        """The torque of ``self(t, q, dq, h_e)`` (same state update); x_F kept for the log."""
        x_d = None if self._x_d_at is None else self._x_d_at(t)[0]
        tau, x_F = self._advance(t, q, dq, h_e, self._f_d_at(t)[0], x_d, kinematics)
        self._x_F.append(x_F)
        return tau

    def signals_at(self, t: np.ndarray) -> dict[str, np.ndarray]:
        """The signals ``self`` logs at the times ``t`` of the samples run by ``command``."""
        signals = {"f_d": self.f_d.sample(t)[0]}
        if self.x_d is not None:
            signals.update(zip(("x_d", "dx_d", "ddx_d"), self.x_d.sample(t)))
        signals["x_F"] = np.array(self._x_F, dtype=float).reshape(len(self._x_F), -1)
        return _split_pose(self.law.task, signals)

    def _advance(
        self,
        t: float,
        q: np.ndarray,
        dq: np.ndarray,
        h_e: np.ndarray,
        f_d: np.ndarray,
        x_d: np.ndarray | None,
        kinematics: Kinematics | None = None,
    ) -> tuple[np.ndarray, np.ndarray]:
        """C_F's state advanced to t, then τ and x_F at t (``kinematics``: x_e, J_A, if known)."""
        law = self.law
        force_error = f_d - _force(h_e, law.task)  # law.force_error of valid arrays
        if self._x_I is None:
            if self.x_I0 is not None:
                self._x_I = self.x_I0.copy()
            else:
                x_e = task_pose(law.model, q, law.task)
                offset = x_e if x_d is None else -task_error(x_d, x_e, law.task)
                self._x_I = offset - law.Kf @ force_error
        else:
            self._x_I = self._x_I + (t - self._t) * self._rate  # type: ignore[operator]
        x_F = self._position_reference(force_error, self._x_I)
        self._rate = self._integral_rate(force_error)
        self._t = t
        if kinematics is None:
            return self._law_torque(q, dq, h_e, x_F, x_d), x_F
        return self._law_torque(q, dq, h_e, x_F, x_d, pose_and_jacobian=kinematics), x_F
