"""Inverting the task Jacobian of an arm: dynamically consistent, damped, with a posture term.

The operational-space inverse-dynamics laws (report §10, 12-15) solve J_A y = a − J̇_A q̇ for
the joint acceleration y. The PPP's J_A is square and constant; a 6-DoF arm's is square but
singular at the wrist, elbow and shoulder singularities, and a 7-DoF arm's is 6 x 7. With a
:class:`Redundancy` the laws use instead the dynamically consistent generalised inverse
(Khatib 1987; Siciliano et al., *Robotics*, §3.5.2 and §8.6)

.. math:: J_A^{\\#} = B^{-1} J_A^T \\big(J_A B^{-1} J_A^T + \\delta^2 I\\big)^{-1}

and add a posture torque in the null space of the task,

.. math:: \\tau = B J_A^{\\#} (a - \\dot J_A \\dot q) + n + (I - J_A^T J_A^{\\#T}) \\tau_0,
          \\qquad \\tau_0 = -K_{null} (q - q_{posture}) - D_{null} \\dot q

With δ = 0, J_A J_A^# = I and J_A B⁻¹ (I − J_Aᵀ J_A^{#T}) = 0: the task acceleration is
exactly a whatever τ_0 (the posture term does not disturb the task), and the redundant
motion is pulled toward q_posture. For a square, regular J_A, J_A^# = J_A⁻¹ and the
projector is zero: the law is the report's.

Damping (singularity robustness, after Nakamura and Chiaverini's damped least squares):
μ_min, the smallest eigenvalue of J_A B⁻¹ J_Aᵀ [1/kg, or 1/(kg m²) on angles], vanishes at a
kinematic singularity. Below the threshold μ_0 the inverse is damped,

.. math:: \\delta^2 = \\mu_0 \\,(1 - \\mu_{min}/\\mu_0)^2 \\quad (\\mu_{min} < \\mu_0),
          \\qquad \\delta = 0 \\text{ otherwise}

continuous with its derivative at μ_min = μ_0 and bounding the inverse by 1/μ_0 at the
singularity: the law stays finite, the task is tracked approximately while δ > 0. Both
μ_min and δ² are functions of q alone, so a run can log them (:meth:`Redundancy.inverse`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from ppp_pin import _validate, linalg
from ppp_pin.control.gains import gain_matrix
from ppp_pin.errors import DimensionError, InvalidArgumentError

__all__ = ["Redundancy", "TaskInverse"]


@dataclass(frozen=True)
class TaskInverse:
    """J_A^# at one configuration and how it was obtained.

    Attributes:
        J_sharp: the dynamically consistent inverse J_A^#, (nv, m).
        mu_min: smallest eigenvalue of J_A B⁻¹ J_Aᵀ.
        damping: δ² added to J_A B⁻¹ J_Aᵀ (0 away from singularities).
    """

    J_sharp: np.ndarray
    mu_min: float
    damping: float

    @property
    def damped(self) -> bool:
        """Whether the inverse was damped (δ > 0)."""
        return self.damping > 0.0


@dataclass(frozen=True, kw_only=True, eq=False)
class Redundancy:
    """How a task-space law inverts J_A and what it does in the task's null space.

    Attributes:
        singular_threshold: μ_0 (module docstring), ≥ 0; 0 never damps.
        q_posture: the posture q_posture [rad], (nv,), or None for no posture term.
        K_null: posture stiffness K_null [N m/rad], (nv, nv) or scalar; needs ``q_posture``.
        D_null: null-space damping D [N m s/rad], (nv, nv) or scalar; needs ``q_posture``.
    """

    singular_threshold: float = 0.0
    q_posture: Any = None
    K_null: Any = 0.0
    D_null: Any = 0.0

    def __post_init__(self) -> None:
        threshold = self.singular_threshold
        if isinstance(threshold, bool) or not np.isfinite(threshold) or threshold < 0:
            raise InvalidArgumentError(
                f"singular_threshold must be a finite number >= 0, got {threshold!r}"
            )
        object.__setattr__(self, "singular_threshold", float(threshold))
        if self.q_posture is None:
            if np.any(np.asarray(self.K_null) != 0) or np.any(np.asarray(self.D_null) != 0):
                raise InvalidArgumentError("K_null and D_null need a q_posture")
            return
        posture = np.asarray(self.q_posture, dtype=float).reshape(-1)
        posture = _validate.vector("q_posture", posture, posture.size)
        posture.setflags(write=False)
        nv = posture.size
        object.__setattr__(self, "q_posture", posture)
        object.__setattr__(self, "K_null", gain_matrix("K_null", self.K_null, nv))
        object.__setattr__(self, "D_null", gain_matrix("D_null", self.D_null, nv))

    def check(self, nv: int, law: str) -> None:
        """Raise :class:`DimensionError` unless the posture has ``nv`` joints."""
        if self.q_posture is not None and len(self.q_posture) != nv:
            raise DimensionError(
                f"{law}: q_posture has {len(self.q_posture)} joints, the robot has nv = {nv}"
            )

    def inverse(self, J_A: np.ndarray, B: np.ndarray) -> TaskInverse:
        """J_A^# = B⁻¹ J_Aᵀ (J_A B⁻¹ J_Aᵀ + δ² I)⁻¹ for the task Jacobian J_A (m, nv)."""
        B_inv_JT = linalg.solve(B, J_A.T)
        lambda_inv = J_A.dot(B_inv_JT)
        lambda_inv = 0.5 * (lambda_inv + lambda_inv.T)
        mu_min = linalg.smallest_eigenvalue(lambda_inv)
        mu_0 = self.singular_threshold
        damping = mu_0 * (1.0 - max(mu_min, 0.0) / mu_0) ** 2 if mu_min < mu_0 else 0.0
        if damping > 0.0:
            lambda_inv = lambda_inv + damping * np.eye(len(lambda_inv))
        J_sharp = linalg.solve(lambda_inv, B_inv_JT.T).T
        return TaskInverse(J_sharp=J_sharp, mu_min=mu_min, damping=float(damping))

    def posture_torque(self, q: np.ndarray, dq: np.ndarray) -> np.ndarray:
        """τ_0 = −K_null (q − q_posture) − D_null q̇ [N m], (nv,); zero without a posture."""
        if self.q_posture is None:
            return np.zeros(len(dq))
        return -self.K_null.dot(q - self.q_posture) - self.D_null.dot(dq)

    def null_space_torque(
        self, J_A: np.ndarray, inverse: TaskInverse, q: np.ndarray, dq: np.ndarray
    ) -> np.ndarray:
        """(I − J_Aᵀ J_A^{#T}) τ_0 [N m], (nv,)."""
        if self.q_posture is None:
            return np.zeros(len(dq))
        tau_0 = self.posture_torque(q, dq)
        return tau_0 - J_A.T.dot(inverse.J_sharp.T.dot(tau_0))

    def gains(self) -> dict[str, Any]:
        """The inversion and the posture term for the result's JSON."""
        out: dict[str, Any] = {
            "inverse": "J_A# = B^-1 J_A^T (J_A B^-1 J_A^T + delta^2 I)^-1, "
            "delta^2 = mu0 (1 - mu_min/mu0)^2 below mu0",
            "singular_threshold": self.singular_threshold,
        }
        if self.q_posture is not None:
            out.update(
                {
                    "null_space": "(I - J_A^T J_A#^T) tau_0, "
                    "tau_0 = -K_null (q - q_posture) - D_null dq",
                    "q_posture": self.q_posture,
                    "K_null": self.K_null,
                    "D_null": self.D_null,
                }
            )
        return out
