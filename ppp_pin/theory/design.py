"""Gain design: PD gains that place the modes of the joint or task loop at (ζ, ω_n)."""

from __future__ import annotations

import math
from typing import Any, NamedTuple

import numpy as np

from ppp_pin.errors import InvalidArgumentError
from ppp_pin.robot import Robot
from ppp_pin.state import RobotState

__all__ = ["Gains", "pd_gains", "task_pd_gains"]


class Gains(NamedTuple):
    """Kp, Kd (nv, nv) or (m, m)."""

    Kp: np.ndarray
    Kd: np.ndarray


def pd_gains(robot: Robot, q: Any, zeta: float, omega_n: float, *, diagonal: bool = True) -> Gains:
    """Joint-space PD gains for damping ζ and natural frequency ω_n [rad/s] at q.

    .. math:: K_p = B(q)\\,\\omega_n^2, \\qquad K_d = 2 \\zeta \\omega_n B(q)

    With ``diagonal`` (default) B is replaced by its diagonal: each joint i of a decoupled
    inertia (the PPP's) gets B_ii s² + K_d,ii s + K_p,ii with exactly ω_n and ζ; with the full
    B the closed loop B q̈ + K_d q̇ + K_p q = 0 (gravity compensated) has every mode at ω_n, ζ
    (B⁻¹K_p = ω_n² I). Units: K_p [N/m or N m/rad], K_d [N s/m or N m s/rad].
    """
    zeta, omega_n = _spec(zeta, omega_n)
    B = RobotState(robot, q).B
    B = np.diag(np.diag(B)) if diagonal else np.array(B)
    return Gains(B * omega_n**2, 2.0 * zeta * omega_n * B)


def task_pd_gains(
    robot: Robot, q: Any, zeta: float, omega_n: float, *, diagonal: bool = True
) -> Gains:
    """Task-space (position) PD gains from the operational inertia B_A = (J_P B⁻¹ J_Pᵀ)⁻¹ at q:

    .. math:: K_P = B_A(q)\\,\\omega_n^2, \\qquad K_D = 2 \\zeta \\omega_n B_A(q)

    [N/m, N s/m]; ``diagonal`` as in :func:`pd_gains`. Needs J_P of full row rank.
    """
    zeta, omega_n = _spec(zeta, omega_n)
    state = RobotState(robot, q)
    J = state.J_P
    B_A = np.linalg.inv(J @ np.linalg.solve(state.B, J.T))
    B_A = 0.5 * (B_A + B_A.T)
    B_A = np.diag(np.diag(B_A)) if diagonal else B_A
    return Gains(B_A * omega_n**2, 2.0 * zeta * omega_n * B_A)


def _spec(zeta: float, omega_n: float) -> tuple[float, float]:
    for label, value in (("zeta", zeta), ("omega_n", omega_n)):
        if (
            isinstance(value, bool)
            or not isinstance(value, (int, float))
            or not math.isfinite(value)
        ):
            raise InvalidArgumentError(f"{label} must be a finite number, got {value!r}")
    if zeta < 0 or omega_n <= 0:
        raise InvalidArgumentError(
            f"need zeta >= 0 and omega_n > 0 [rad/s], got zeta = {zeta}, omega_n = {omega_n}"
        )
    return float(zeta), float(omega_n)
