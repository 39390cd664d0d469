"""ZYZ Euler angles (Siciliano et al. §2.4.1) and the standard DH transform (§2.8.2).

φ = (φ, θ, ψ) with R = Rz(φ) Ry(θ) Rz(ψ) (eq. 2.18); the angular velocity is ω = T(φ) φ̇
(eq. 3.64). :mod:`ppp_pin.kinematics` re-exports these functions; the robot state
(:mod:`ppp_pin.state`) uses them for the pose task's x_e, J_A and J̇_A q̇.
:func:`dh_transform` lives here, below both :mod:`ppp_pin.cards` and :mod:`ppp_pin.kinematics`
(which reads the PPP's card), so that both use the one function without an import circle.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ppp_pin import _validate, linalg
from ppp_pin.errors import InvalidArgumentError

__all__ = [
    "ROTATION_TOL",
    "T_zyz",
    "T_zyz_dot",
    "T_zyz_inverse",
    "dh_entries",
    "dh_transform",
    "euler_zyz",
    "rotation_zyz",
    "wrap_angles",
]

#: |RᵀR − I| accepted by :func:`euler_zyz` as a rotation matrix.
ROTATION_TOL = 1e-6

_IDENTITY = np.eye(3)
_IDENTITY.setflags(write=False)


def dh_transform(theta: float, alpha: float, a: float, d: float) -> np.ndarray:
    """A = Rz(θ) Tz(d) Tx(a) Rx(α): one row of a standard DH table (Siciliano eq. 2.52).

    Written without Pinocchio: the reference the URDF frames are checked against, the
    cards' joint origins and :func:`ppp_pin.kinematics.dh_chain` all use this one function.

    Args:
        theta: θ, rotation about z_{i-1} [rad] (plus q_i for a revolute joint).
        alpha: α, twist about x_i [rad].
        a: a, length along x_i [m].
        d: d, offset along z_{i-1} [m] (plus q_i for a prismatic joint).

    Returns:
        The (4, 4) homogeneous transform
        [[cθ, -sθ cα, sθ sα, a cθ], [sθ, cθ cα, -cθ sα, a sθ], [0, sα, cα, d], [0, 0, 0, 1]].
    """
    cosines = math.cos(theta), math.sin(theta), math.cos(alpha), math.sin(alpha)
    return np.array(dh_entries(*cosines, a, d), dtype=float)


def dh_entries(ct: Any, st: Any, ca: Any, sa: Any, a: Any, d: Any) -> list[list[Any]]:
    """The 16 entries of A = Rz(θ) Tz(d) Tx(a) Rx(α), row by row, from cθ, sθ, cα, sα, a [m]
    and d [m]: numbers for :func:`dh_transform`, sympy expressions for the symbolic
    derivation (:mod:`ppp_pin.symbolic`), so that the matrix is written once."""
    return [
        [ct, -st * ca, st * sa, a * ct],
        [st, ct * ca, -ct * sa, a * st],
        [0, sa, ca, d],
        [0, 0, 0, 1],
    ]


def rotation_zyz(angles: Any) -> np.ndarray:
    """R = Rz(φ) Ry(θ) Rz(ψ) for ZYZ angles (φ, θ, ψ) [rad] (Siciliano eq. 2.18)."""
    phi, theta, psi = _validate.vector("angles", angles, 3).tolist()
    cf, sf, ct, st, cp, sp = (
        math.cos(phi),
        math.sin(phi),
        math.cos(theta),
        math.sin(theta),
        math.cos(psi),
        math.sin(psi),
    )
    return np.array(
        [
            [cf * ct * cp - sf * sp, -cf * ct * sp - sf * cp, cf * st],
            [sf * ct * cp + cf * sp, -sf * ct * sp + cf * cp, sf * st],
            [-st * cp, st * sp, ct],
        ]
    )


def _check_rotation(R: np.ndarray) -> None:
    """Raise unless R (3, 3) is a rotation matrix: RᵀR = I within :data:`ROTATION_TOL`, det +1."""
    orthogonality = float(np.abs(R.T.dot(R) - _IDENTITY).max())
    (a, b, c), (d, e, f), (g, h, i) = R.tolist()
    determinant = a * (e * i - f * h) - b * (d * i - f * g) + c * (d * h - e * g)
    if orthogonality > ROTATION_TOL or determinant < 0.0:
        raise InvalidArgumentError(
            f"R must be a rotation matrix (R^T R = I within {ROTATION_TOL:g}, det R = +1), "
            f"got |R^T R - I| = {orthogonality:.3g}, det R = {determinant:.6g}"
        )


def euler_zyz(R: Any, branch: int = 1, singular_tol: float = 1e-9) -> np.ndarray:
    """ZYZ Euler angles (φ, θ, ψ) [rad] of a rotation matrix.

    Args:
        R: 3x3 rotation matrix.
        branch: ``+1`` (default) returns θ ∈ [0, π] (Siciliano eq. 2.19); ``-1`` returns the
            other solution, θ ∈ [-π, 0] (eq. 2.20). Both rebuild R. For the PPP's end effector
            the default gives (π/2, π/2, π/2); the report prints the other branch,
            (-π/2, -π/2, -π/2).
        singular_tol: |sin θ| below which the rotation is treated as singular.

    Raises:
        InvalidArgumentError: ``R`` is not a rotation matrix, or ``branch`` is not ±1.

    Singular case (θ = 0 or π, r33 = ±1): only φ ± ψ is defined. Then φ = 0 is chosen and ψ
    carries the whole rotation about z: ψ = atan2(r21, r11) for θ = 0,
    ψ = atan2(r21, r22) for θ = π.
    """
    R = _validate.matrix("R", R, (3, 3))
    if branch not in (1, -1):
        raise InvalidArgumentError(f"branch must be +1 or -1, got {branch!r}")
    _check_rotation(R)
    (r11, _r12, r13), (r21, r22, r23), (r31, r32, r33) = R.tolist()
    sin_theta = math.hypot(r13, r23)
    if sin_theta < singular_tol:
        if r33 > 0:
            return np.array([0.0, 0.0, math.atan2(r21, r11)])
        return np.array([0.0, math.pi, math.atan2(r21, r22)])
    if branch == 1:
        return np.array(
            [math.atan2(r23, r13), math.atan2(sin_theta, r33), math.atan2(r32, -r31)]
        )
    return np.array([math.atan2(-r23, -r13), math.atan2(-sin_theta, r33), math.atan2(-r32, r31)])


def T_zyz(angles: Any) -> np.ndarray:
    """T(φ), 3x3, with ω = T(φ) φ̇ for ZYZ angles (Siciliano eq. 3.64); singular at sin θ = 0."""
    phi, theta, _ = _validate.vector("angles", angles, 3).tolist()
    return np.array(
        [
            [0.0, -math.sin(phi), math.cos(phi) * math.sin(theta)],
            [0.0, math.cos(phi), math.sin(phi) * math.sin(theta)],
            [1.0, 0.0, math.cos(theta)],
        ]
    )


def T_zyz_inverse(angles: Any, damping: float) -> np.ndarray:
    """T(φ)⁺ = Tᵀ (T Tᵀ + λ² I)⁻¹, λ = ``damping``: T(φ)⁻¹ away from sin θ = 0, bounded at it."""
    T = T_zyz(angles)
    return linalg.solve(T.dot(T.T) + damping**2 * _IDENTITY, T).T  # (T Tᵀ + λ² I) is symmetric


def T_zyz_dot(angles: Any, rates: Any) -> np.ndarray:
    """Ṫ(φ, φ̇), the time derivative of :func:`T_zyz` for Euler rates φ̇ [rad/s]."""
    phi, theta, _ = _validate.vector("angles", angles, 3).tolist()
    dphi, dtheta, _ = _validate.vector("rates", rates, 3).tolist()
    sf, cf, st, ct = math.sin(phi), math.cos(phi), math.sin(theta), math.cos(theta)
    return np.array(
        [
            [0.0, -cf * dphi, -sf * st * dphi + cf * ct * dtheta],
            [0.0, -sf * dphi, cf * st * dphi + sf * ct * dtheta],
            [0.0, 0.0, -st * dtheta],
        ]
    )


def wrap_angles(error: np.ndarray) -> np.ndarray:
    """A pose error (p̃, φ̃) (6,) with its ZYZ angle differences φ̃ wrapped into (−π, π] (in
    place; returned): the analytical orientation error of Siciliano §3.7.3."""
    error[3:] = -np.remainder(-error[3:] + np.pi, 2.0 * np.pi) + np.pi
    return error
