"""Joint-space control laws: PD with gravity compensation (§6) and inverse dynamics (§7)."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
import pinocchio as pin

from ppp_pin import _validate
from ppp_pin.control._binding import ReferenceBinding
from ppp_pin.control.gains import gain_matrix
from ppp_pin.robot import Robot
from ppp_pin.trajectory import Trajectory

__all__ = ["JointInverseDynamics", "JointPD", "JointTracking"]


def _joint_vectors(robot: Robot, **vectors: Any) -> tuple[np.ndarray, ...]:
    """Each of ``vectors`` validated, in the order given: positions (names ``q``, ``q_d``) of
    nq entries, velocities and accelerations of nv (the public ``torque`` methods' boundary)."""
    return _validate.vectors(lambda name: robot.nq if name in ("q", "q_d") else robot.nv, **vectors)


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

    def torque(self, q: np.ndarray, dq: np.ndarray, q_d: np.ndarray) -> np.ndarray:
        """τ [N or N m] (nv,) for the state (q, q̇) and the set point q_d."""
        q, dq, q_d = _joint_vectors(self.model, q=q, dq=dq, q_d=q_d)
        return self._torque(q, dq, q_d)

    def _torque(self, q: np.ndarray, dq: np.ndarray, q_d: np.ndarray) -> np.ndarray:
        """:meth:`torque`, unvalidated."""
        tau = self.Kp.dot(q_d - q) - self.Kd.dot(dq)
        if self.gravity_compensation:
            tau = tau + pin.computeGeneralizedGravity(self.model.model, self.model.data, q)
        return tau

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
    figure 10), F its URDF joint damping; B y + C q̇ + g is evaluated in one RNEA pass with the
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
        object.__setattr__(self, "_damping", np.array(self.model.model.damping, dtype=float))

    def torque(
        self,
        q: np.ndarray,
        dq: np.ndarray,
        q_d: np.ndarray,
        dq_d: np.ndarray,
        ddq_d: np.ndarray,
    ) -> np.ndarray:
        """τ [N or N m] (nv,) for the state (q, q̇) and the reference (q_d, q̇_d, q̈_d)."""
        vectors = _joint_vectors(self.model, q=q, dq=dq, q_d=q_d, dq_d=dq_d, ddq_d=ddq_d)
        return self._torque(*vectors)

    def _torque(
        self,
        q: np.ndarray,
        dq: np.ndarray,
        q_d: np.ndarray,
        dq_d: np.ndarray,
        ddq_d: np.ndarray,
    ) -> np.ndarray:
        """:meth:`torque`, unvalidated."""
        y = ddq_d + self.Kd.dot(dq_d - dq) + self.Kp.dot(q_d - q)
        tau = pin.rnea(self.model.model, self.model.data, q, dq, y)
        return tau + self._damping * dq  # type: ignore[attr-defined]

    def gains(self) -> dict[str, Any]:
        """The law's name and gains for the result's JSON."""
        return {
            "law": "tau = B(q) [ddq_d + Kd (dq_d - dq) + Kp (q_d - q)] + n(q, dq)",
            "Kp": self.Kp,
            "Kd": self.Kd,
        }


@dataclass(frozen=True, eq=False)
class JointTracking(ReferenceBinding):
    """Binds a joint-space law to a reference q_d(t); logs ``q_d``, ``dq_d``, ``ddq_d``.

    The law must have ``torque(q, dq, q_d)`` or, with ``feedforward=True``,
    ``torque(q, dq, q_d, dq_d, ddq_d)``.
    """

    law: Any
    reference: Trajectory
    feedforward: bool = False

    def __call__(
        self, t: float, q: np.ndarray, dq: np.ndarray, h_e: np.ndarray
    ) -> tuple[np.ndarray, Mapping[str, np.ndarray]]:
        q_d, dq_d, ddq_d = self.reference(t)
        return self._torque(q, dq, q_d, dq_d, ddq_d), {"q_d": q_d, "dq_d": dq_d, "ddq_d": ddq_d}

    def command(self, t: float, q: np.ndarray, dq: np.ndarray, h_e: np.ndarray) -> np.ndarray:
        """The torque of ``self(t, q, dq, h_e)``, without the signals (``Controller.command``)."""
        return self._torque(q, dq, *self._reference_at(t))  # type: ignore[attr-defined]

    def signals_at(self, t: np.ndarray) -> dict[str, np.ndarray]:
        """The signals ``self`` logs, at every time of ``t`` at once (the reference's)."""
        q_d, dq_d, ddq_d = self.reference.sample(t)
        return {"q_d": q_d, "dq_d": dq_d, "ddq_d": ddq_d}

    def _torque(
        self, q: np.ndarray, dq: np.ndarray, q_d: np.ndarray, dq_d: np.ndarray, ddq_d: np.ndarray
    ) -> np.ndarray:
        if self.feedforward:
            return self._law_torque(q, dq, q_d, dq_d, ddq_d)  # type: ignore[attr-defined]
        return self._law_torque(q, dq, q_d)  # type: ignore[attr-defined]
