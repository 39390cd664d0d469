"""What the closed-loop analysis asks a law: its torque's derivatives, in closed form.

Each law of this package has, beside its ``torque(state, reference)``, a
``torque_derivatives(state, reference)`` that returns the partial derivatives of that torque
(:class:`TorqueDerivatives`) or raises :class:`NoClosedForm` where it has none (a pose task, a
redundancy, q̇ ≠ 0 for the task laws); :mod:`ppp_pin.analysis` then takes finite differences
of the torque instead, as it does for a law of the user's that has no such method. The two
schemes with internal states (admittance, force control) also give the analysis those states
(``loop_states``: :mod:`ppp_pin.control.interaction`).
"""

from __future__ import annotations

from typing import Any, NamedTuple

import numpy as np
import pinocchio as pin

from ppp_pin.state import RobotState

__all__ = [
    "EXACT_ERROR_DYNAMICS",
    "NoClosedForm",
    "StateDerivatives",
    "TorqueDerivatives",
    "check_covered",
    "jacobian_derivatives",
    "resolved_derivatives",
    "rnea_derivatives",
    "transpose_product",
]

_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
#: The inverse-dynamics laws' error dynamics with their own model as the plant (§7, §10).
EXACT_ERROR_DYNAMICS = "e'' + Kd e' + Kp e = 0, e = reference - output (exact model)"


class NoClosedForm(Exception):  # noqa: N818 (a signal, not an error the user sees)
    """The law's torque derivative has no closed form here (pose task, redundancy, q̇ ≠ 0)."""


class TorqueDerivatives(NamedTuple):
    """∂τ/∂(each input of a law's torque), at a state and a reference.

    Attributes:
        q: ∂τ/∂q (nv, nv) at fixed q̇, measured force h_e and reference.
        dq: ∂τ/∂q̇ (nv, nv).
        h_e: ∂τ/∂h_e (nv, 3): the measured force's part (zeros for a law that reads none).
        reference: ∂τ/∂(each vector of the reference), in its fields' order, (nv, size) each
            (None for a field the reference leaves None).
    """

    q: np.ndarray
    dq: np.ndarray
    h_e: np.ndarray
    reference: tuple[np.ndarray | None, ...]


class StateDerivatives(NamedTuple):
    """The partials of a law's internal states c in a closed loop (``loop_states(loop)`` of
    the admittance and force laws), constant: the reference and ċ are linear in c and h_A.

    Attributes:
        reference_c: ∂(each vector of the law's reference)/∂c, (size, nc) each.
        reference_h: ∂(each vector of the reference)/∂h_A, (size, m) each.
        rate_c: ∂ċ/∂c (nc, nc).
        rate_h: ∂ċ/∂h_A (nc, m).
    """

    reference_c: tuple[np.ndarray, ...]
    reference_h: tuple[np.ndarray, ...]
    rate_c: np.ndarray
    rate_h: np.ndarray


def jacobian_derivatives(state: RobotState) -> list[np.ndarray]:
    """∂J_P/∂q_k (3, nv) for each k at the state's q: J̇_P at q̇ = e_k (J̇ = Σ_k ∂J/∂q_k q̇_k)."""
    model, data, frame = state.model, state.data, state.frame_id
    out = []
    for k in range(model.nv):
        e_k = np.zeros(model.nv)
        e_k[k] = 1.0
        pin.computeJointJacobiansTimeVariation(model, data, state.q, e_k)
        pin.updateFramePlacements(model, data)
        J_dot = pin.getFrameJacobianTimeVariation(model, data, frame, _LWA)
        out.append(np.array(J_dot).reshape(6, model.nv)[:3])
    return out


def rnea_derivatives(
    robot: Any, q: np.ndarray, dq: np.ndarray, ddq: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """∂RNEA/∂q, ∂RNEA/∂q̇ and ∂RNEA/∂q̈ = B(q) (symmetric) of ``robot`` (a Robot) at (q, q̇, q̈)."""
    dq_part, dv_part, B = pin.computeRNEADerivatives(robot.model, robot.data, q, dq, ddq)
    return np.array(dq_part), np.array(dv_part), np.triu(B) + np.triu(B, 1).T


def transpose_product(dJ: list[np.ndarray], force: np.ndarray) -> np.ndarray:
    """∂(J_Pᵀ f)/∂q at a fixed f [N] (3,): column k is (∂J_P/∂q_k)ᵀ f."""
    return np.column_stack([d.T @ force for d in dJ])


def check_covered(law: Any, state: RobotState) -> None:
    """Raise :class:`NoClosedForm` unless the task law's closed form covers ``state``: the
    position task without redundancy or null-space term, at q̇ = 0 (where C q̇ and J̇ q̇,
    quadratic in q̇, have no first-order part)."""
    if np.any(state.dq != 0.0):
        raise NoClosedForm("the closed-form law derivative is taken at q̇ = 0")
    posture = getattr(getattr(law, "null_space", None), "q_posture", None)
    if law.task != "position" or getattr(law, "redundancy", None) is not None or (
        posture is not None
    ):
        raise NoClosedForm(
            "the closed-form law derivative covers the position task without redundancy"
        )


def resolved_derivatives(
    state: RobotState,
    acceleration: np.ndarray,
    a_q: np.ndarray,
    a_dq: np.ndarray,
    a_h: np.ndarray,
    a_reference: tuple[np.ndarray | None, ...],
    contact: bool,
) -> TorqueDerivatives:
    """The derivatives of the resolved-acceleration torque
    (:func:`~ppp_pin.control.task.resolved_acceleration_torque`, position task, q̇ = 0)

    .. math:: \\tau = \\mathrm{RNEA}(q, \\dot q, y) + F \\dot q\\,[+ J_P^T h_e], \\qquad
              y = J_P^{-1} a, \\qquad
              \\frac{\\partial y}{\\partial q} = J_P^{-1}\\Big(\\frac{\\partial a}{\\partial q}
              - \\Big[\\frac{\\partial J_P}{\\partial q_k} y\\Big]_k\\Big)

    given the law's task acceleration a (3,) and its partials a_q, a_dq (3, nv), a_h (3, 3) and
    a_reference (3, size each) on the state of the law's own model (``state``)."""
    J = state.J_P
    dJ = jacobian_derivatives(state)
    J_inv = np.linalg.inv(J)
    y = J_inv @ acceleration
    dRq, dRv, B = rnea_derivatives(state.robot, state.q, state.dq, y)
    BJ = B @ J_inv
    tau_q = dRq + B @ (J_inv @ (a_q - np.column_stack([d @ y for d in dJ])))
    tau_h = BJ @ a_h
    if contact:  # + J_Pᵀ h_e(q)
        tau_q = tau_q + transpose_product(dJ, state.h_e)
        tau_h = tau_h + J.T
    damping = np.diag(np.asarray(state.model.damping, float))
    reference = tuple(None if a is None else BJ @ a for a in a_reference)
    return TorqueDerivatives(tau_q, dRv + damping + BJ @ a_dq, tau_h, reference)
