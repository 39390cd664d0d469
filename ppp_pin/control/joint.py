"""Joint-space control laws: PD with gravity compensation (§6) and inverse dynamics (§7)."""

from __future__ import annotations

import warnings
from dataclasses import dataclass
from typing import Any

import numpy as np

from ppp_pin.control.deprecated import old_arguments
from ppp_pin.control.gains import gain_matrix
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
