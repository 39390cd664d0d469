"""Joint-space control laws: PD with gravity compensation (§6) and inverse dynamics (§7)."""

from __future__ import annotations

import warnings
from dataclasses import dataclass
from typing import Any

import numpy as np
import pinocchio as pin

from ppp_pin.control.deprecated import old_arguments
from ppp_pin.control.gains import gain_matrix
from ppp_pin.control.linear import EXACT_ERROR_DYNAMICS, TorqueDerivatives, rnea_derivatives
from ppp_pin.control.references import JointReference, SampledReference
from ppp_pin.robot import Robot
from ppp_pin.state import RobotState
from ppp_pin.trajectory import Trajectory

__all__ = ["JointInverseDynamics", "JointPD", "JointTracking"]


def _old_call(
    law: Any, names: tuple[str, ...], state: Any, reference: Any, rest: tuple[Any, ...]
) -> tuple[RobotState, JointReference]:
    """The state and reference of a 0.1-style ``torque(q, dq, q_d[, dq_d, ddq_d])`` call."""
    given = old_arguments(law, names, (state, reference, *rest), len(names), "state, reference")
    state = RobotState(law.model, given["q"], given["dq"])
    return state, JointReference(given["q_d"], given.get("dq_d"), given.get("ddq_d"))


@dataclass(frozen=True, kw_only=True, eq=False)
class JointPD:
    """Joint-space PD control with gravity compensation (report §6).

    .. math:: \\tau = g(q) + K_p (q_d - q) - K_d \\dot q

    Attributes:
        model: the robot model the law uses for g(q) (may differ from the plant).
        Kp: proportional gain [N/m or N m/rad], (nv, nv), symmetric positive semi-definite.
        Kd: derivative gain [N s/m or N m s/rad], (nv, nv).
        gravity_compensation: include g(q) (``False`` reproduces report figure 5).
    """

    model: Robot
    Kp: Any
    Kd: Any
    gravity_compensation: bool = True

    def __post_init__(self) -> None:
        nv = self.model.nv
        object.__setattr__(self, "Kp", gain_matrix("Kp", self.Kp, nv))
        object.__setattr__(self, "Kd", gain_matrix("Kd", self.Kd, nv))

    def torque(self, state: RobotState, reference: JointReference, *old: Any) -> np.ndarray:
        """τ [N or N m] (nv,) for the state (q, q̇) and the set point q_d of ``reference``."""
        if not isinstance(state, RobotState):
            state, reference = _old_call(self, ("q", "dq", "q_d"), state, reference, old)
        own = state.of(self.model)
        tau = self.Kp.dot(reference.q - own.q) - self.Kd.dot(own.dq)
        return tau + own.g if self.gravity_compensation else tau

    def torque_derivatives(self, state: RobotState, reference: JointReference) -> TorqueDerivatives:
        """∂τ/∂q = ∂g/∂q − K_p (∂g/∂q of the law's model, with gravity compensation),
        ∂τ/∂q̇ = −K_d, ∂τ/∂(q_d, q̇_d, q̈_d) = (K_p, 0, 0)."""
        tau_q = -self.Kp
        if self.gravity_compensation:
            model = self.model
            q = state.of(model).q
            tau_q = tau_q + pin.computeGeneralizedGravityDerivatives(model.model, model.data, q)
        zero = np.zeros_like(self.Kp)
        return TorqueDerivatives(tau_q, -self.Kd, np.zeros((len(zero), 3)), (self.Kp, zero, zero))

    def equilibrium(self, loop: Any) -> tuple[np.ndarray, str]:
        """q* at rest on ``loop.robot`` at the set point q_d: q_d, or without gravity
        compensation the first guess q* = q_d − K_p⁻¹ g(q_d) of K_p (q_d − q*) = g(q*)."""
        q_d = np.asarray(loop.set_point, float)
        if self.gravity_compensation:
            return q_d, "q* = q_d"
        g = RobotState(loop.robot, q_d).g
        return q_d - np.linalg.solve(self.Kp, g), "Kp (q_d - q*) = g(q*)"

    def gains(self) -> dict[str, Any]:
        """The law's name and gains for the result's JSON."""
        return {
            "law": "tau = g(q) + Kp (q_d - q) - Kd dq"
            if self.gravity_compensation
            else "tau = Kp (q_d - q) - Kd dq",
            "Kp": self.Kp,
            "Kd": self.Kd,
            "gravity_compensation": self.gravity_compensation,
        }


@dataclass(frozen=True, kw_only=True, eq=False)
class JointInverseDynamics:
    """Joint-space inverse dynamics control (report §7).

    .. math:: \\tau = B(q)\\,[\\ddot q_d + K_d(\\dot q_d - \\dot q) + K_p(q_d - q)] + n(q, \\dot q),
              \\qquad n = C(q, \\dot q)\\dot q + F \\dot q + g(q)

    B, C and g are those of ``model`` (the law's model, which may differ from the plant: report
    figure 10), F its URDF joint damping; B y + n is evaluated in one RNEA pass with the
    acceleration y = q̈_d + K_d(q̇_d − q̇) + K_p(q_d − q). With the true model the closed loop is
    the linear ë + K_d ė + K_p e = 0, e = q_d − q, for every joint.

    Attributes:
        model: the robot model the law uses for B, C, g and F (may differ from the plant).
        Kp: proportional gain [1/s²], (nv, nv), symmetric positive semi-definite.
        Kd: derivative gain [1/s], (nv, nv).
    """

    model: Robot
    Kp: Any
    Kd: Any

    def __post_init__(self) -> None:
        nv = self.model.nv
        object.__setattr__(self, "Kp", gain_matrix("Kp", self.Kp, nv))
        object.__setattr__(self, "Kd", gain_matrix("Kd", self.Kd, nv))

    def torque(self, state: RobotState, reference: JointReference, *old: Any) -> np.ndarray:
        """τ [N or N m] (nv,) for the state (q, q̇) and the reference (q_d, q̇_d, q̈_d)."""
        if not isinstance(state, RobotState):
            names = ("q", "dq", "q_d", "dq_d", "ddq_d")
            state, reference = _old_call(self, names, state, reference, old)
        own = state.of(self.model)
        q_d, dq_d, ddq_d = reference
        y = ddq_d + self.Kd.dot(dq_d - own.dq) + self.Kp.dot(q_d - own.q)
        return own.required_torque(y)

    def torque_derivatives(self, state: RobotState, reference: JointReference) -> TorqueDerivatives:
        """With τ = RNEA(q, q̇, y) + F q̇ of the law's model: ∂τ/∂q = ∂RNEA/∂q − B K_p,
        ∂τ/∂q̇ = ∂RNEA/∂q̇ + F − B K_d, ∂τ/∂(q_d, q̇_d, q̈_d) = (B K_p, B K_d, B)."""
        own = state.of(self.model)
        q_d, dq_d, ddq_d = reference
        y = ddq_d + self.Kd.dot(dq_d - own.dq) + self.Kp.dot(q_d - own.q)
        dRq, dRv, B = rnea_derivatives(self.model, own.q, own.dq, y)
        damping = np.diag(np.asarray(self.model.model.damping, float))
        reference_part = (B @ self.Kp, B @ self.Kd, B)
        tau_dq = dRv + damping - B @ self.Kd
        return TorqueDerivatives(dRq - B @ self.Kp, tau_dq, np.zeros((len(B), 3)), reference_part)

    def equilibrium(self, loop: Any) -> tuple[np.ndarray, str]:
        """q* = q_d with the true model; with a model B̂, ĝ other than the plant's the first
        guess of B̂ K_p (q_d − q*) = g(q*) − ĝ(q*) (q̇ = 0)."""
        q_d = np.asarray(loop.set_point, float)
        if self.model is loop.robot:
            return q_d, "q* = q_d"
        own, plant = RobotState(self.model, q_d), RobotState(loop.robot, q_d)
        sag = np.linalg.solve(own.B @ self.Kp, plant.g - own.g)
        return q_d - sag, "B_hat Kp (q_d - q*) = g(q*) - g_hat(q*) (model mismatch)"

    def error_dynamics(self) -> tuple[np.ndarray, np.ndarray, str]:
        """(K_p, K_d) of the error's ë + K_d ė + K_p e = 0 with the exact model, and its text."""
        return self.Kp, self.Kd, EXACT_ERROR_DYNAMICS

    def gains(self) -> dict[str, Any]:
        """The law's name and gains for the result's JSON."""
        return {
            "law": "tau = B(q) [ddq_d + Kd (dq_d - dq) + Kp (q_d - q)] + n(q, dq)",
            "Kp": self.Kp,
            "Kd": self.Kd,
        }


class JointTracking:
    """Binds a joint-space law to a reference trajectory q_d(t); logs ``q_d``, ``dq_d``,
    ``ddq_d`` (a :class:`~ppp_pin.control.controller.Controller`).

    Args:
        law: a law with ``torque(state, JointReference)`` (JointPD uses q_d only).
        reference: q_d(t), with nv components.
        feedforward: deprecated and ignored (every law now gets q_d, q̇_d and q̈_d).
    """

    def __init__(self, law: Any, reference: Trajectory, feedforward: bool | None = None) -> None:
        if feedforward is not None:
            warnings.warn(
                "JointTracking(feedforward=...) is deprecated and ignored: the law gets the "
                "whole JointReference (q_d, dq_d, ddq_d)",
                DeprecationWarning,
                stacklevel=2,
            )
        self.law = law
        self.reference = reference
        self._sampled: SampledReference | None = None
        self._reference_at: Any = None

    def reset(self, sample_times: np.ndarray) -> None:
        """Sample the reference at every time of the run."""
        size = self.law.model.nv
        self._sampled = SampledReference(self.reference, JointReference, sample_times, size)
        self._reference_at = self._sampled.at

    def command(self, t: float, state: RobotState) -> np.ndarray:
        """τ of the law for the state at t [s]."""
        return self.law.torque(state, self._reference_at(t))

    def signals(self) -> dict[str, np.ndarray]:
        """q_d, q̇_d, q̈_d at every sample time, (N, nv) each."""
        q_d, dq_d, ddq_d = self._sampled.table  # type: ignore[union-attr]
        return {"q_d": q_d, "dq_d": dq_d, "ddq_d": ddq_d}
