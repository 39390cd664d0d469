"""Adaptive joint-space control (report §8): the Slotine–Li law with its update law.

The plant must be linear in its dynamic parameters θ through a regressor Y:

.. math:: B(q)\\ddot q_r + C(q, \\dot q)\\dot q_r + F\\dot q_r + g(q) = Y(q, \\dot q, \\dot q_r,
          \\ddot q_r)\\,\\theta

Two regressors are provided: :class:`LinkRegressor`, the report's 1-DoF link under gravity
(θ = [I, F, G]), and :class:`PinocchioRegressor`, Pinocchio's joint torque regressor
(10 inertial parameters per body) restricted to chosen columns.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from types import SimpleNamespace
from typing import Any, NamedTuple, Protocol

import numpy as np
import pinocchio as pin

from ppp_pin import _validate
from ppp_pin.control.deprecated import old_arguments
from ppp_pin.control.gains import gain_matrix
from ppp_pin.control.linear import NoClosedForm, TorqueDerivatives, rnea_derivatives
from ppp_pin.control.references import JointReference, SampledReference
from ppp_pin.errors import DimensionError
from ppp_pin.robot import Robot
from ppp_pin.state import RobotState
from ppp_pin.trajectory import Trajectory

__all__ = [
    "AdaptiveTorque",
    "AdaptiveTracking",
    "LinkRegressor",
    "PinocchioRegressor",
    "Regressor",
    "SlotineLi",
]


class Regressor(Protocol):
    """Y(q, q̇, q̇_r, q̈_r), (nv, p), with Y θ = B q̈_r + C(q, q̇) q̇_r + F q̇_r + g.

    It may have ``derivatives(q, dq, dq_r, ddq_r, theta)``: ∂(Y θ)/∂(q, q̇, q̇_r, q̈_r), (nv, nv)
    each, for :meth:`SlotineLi.torque_derivatives` (without, the analysis differentiates)."""

    nv: int
    parameter_names: tuple[str, ...]

    def __call__(
        self, q: np.ndarray, dq: np.ndarray, dq_r: np.ndarray, ddq_r: np.ndarray
    ) -> np.ndarray: ...


class AdaptiveTorque(NamedTuple):
    """What :meth:`SlotineLi.torque` returns: τ [N or N m] (nv,), θ̂̇ (p,) and σ (nv,)."""

    tau: np.ndarray
    theta_hat_rate: np.ndarray
    sigma: np.ndarray


@dataclass(frozen=True)
class LinkRegressor:
    """The 1-DoF link of report §8.2, I q̈ + F q̇ + G sin q = τ:

    .. math:: Y(q, \\dot q_r, \\ddot q_r) = [\\ddot q_r \\;\\; \\dot q_r \\;\\; \\sin q],
              \\qquad \\theta = [I \\;\\; F \\;\\; G]^T

    I [kg m²] inertia about the joint axis, F [N m s/rad] viscous damping, G = m g l_c [N m].
    The report writes θ = [F, I, G] against the same Y, pairing q̈_r with F and q̇_r with I;
    that contradicts its own plant equation (I multiplies q̈), so θ here is ordered [I, F, G].
    """

    nv: int = 1
    parameter_names: tuple[str, ...] = ("I", "F", "G")

    def __call__(
        self, q: np.ndarray, dq: np.ndarray, dq_r: np.ndarray, ddq_r: np.ndarray
    ) -> np.ndarray:
        return np.array([[ddq_r[0], dq_r[0], np.sin(q[0])]])

    def derivatives(
        self, q: np.ndarray, dq: np.ndarray, dq_r: np.ndarray, ddq_r: np.ndarray, theta: Any
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """∂(Y θ)/∂(q, q̇, q̇_r, q̈_r) = (G cos q, 0, F, I), (1, 1) each, θ = [I, F, G]."""
        inertia, damping, gravity = (np.array([[float(value)]]) for value in theta)
        return gravity * np.cos(q[0]), np.zeros((1, 1)), damping, inertia

    @staticmethod
    def true_parameters(robot: Robot) -> np.ndarray:
        """θ = [I, F, G] of a 1-DoF URDF link: I from CRBA, F its damping, G = g(π/2)."""
        if robot.nv != 1:
            raise DimensionError(f"LinkRegressor needs a 1-DoF robot, got nv = {robot.nv}")
        model, data = robot.model, robot.data
        inertia = pin.crba(model, data, np.zeros(1))[0, 0]
        gravity = pin.computeGeneralizedGravity(model, data, np.array([np.pi / 2]))[0]
        return np.array([inertia, float(model.damping[0]), gravity])


@dataclass(frozen=True, eq=False)
class PinocchioRegressor:
    """Pinocchio's joint torque regressor, ``computeJointTorqueRegressor(q, q̇_r, q̈_r)``.

    Pinocchio's regressor gives Y(q, v, a) θ = B(q) a + C(q, v) v + g(q) with θ the ten
    inertial parameters of every body (m, m c, the rotational inertia at the joint frame:
    ``Inertia.toDynamicParameters``). With v = q̇_r this is C(q, q̇_r) q̇_r, not the
    C(q, q̇) q̇_r of Slotine–Li; the two agree when C ≡ 0, as on the PPP (no link rotates), so
    this regressor is exact there and an approximation on robots with rotating links. Joint
    damping is not included (the PPP has none).

    Attributes:
        robot: the robot whose kinematic structure defines Y (its inertias are not used).
        columns: which of the 10 nbodies parameters to estimate; the others are left out of
            Y θ (they must not matter: e.g. the PPP's torques depend on its masses only).
    """

    robot: Robot
    columns: tuple[int, ...]
    parameter_names: tuple[str, ...] = field(init=False)

    _NAMES = ("m", "mc_x", "mc_y", "mc_z", "I_xx", "I_xy", "I_yy", "I_xz", "I_yz", "I_zz")

    def __post_init__(self) -> None:
        count = 10 * (self.robot.model.njoints - 1)
        columns = tuple(int(c) for c in self.columns)
        if not columns or min(columns) < 0 or max(columns) >= count:
            raise DimensionError(f"columns must lie in [0, {count}), got {self.columns!r}")
        object.__setattr__(self, "columns", columns)
        names = tuple(f"{self._NAMES[c % 10]}_{c // 10 + 1}" for c in columns)
        object.__setattr__(self, "parameter_names", names)

    @property
    def nv(self) -> int:
        """Number of joints."""
        return self.robot.nv

    @staticmethod
    def all_parameters(robot: Robot) -> np.ndarray:
        """The 10 nbodies true inertial parameters of ``robot``, body after body."""
        return np.concatenate(
            [
                np.asarray(robot.model.inertias[i].toDynamicParameters()).ravel()
                for i in range(1, robot.model.njoints)
            ]
        )

    def true_parameters(self, robot: Robot) -> np.ndarray:
        """The selected entries of :meth:`all_parameters` for ``robot``."""
        return self.all_parameters(robot)[list(self.columns)]

    def __call__(
        self, q: np.ndarray, dq: np.ndarray, dq_r: np.ndarray, ddq_r: np.ndarray
    ) -> np.ndarray:
        model = self.robot.model
        Y = pin.computeJointTorqueRegressor(model, self.robot.data, q, dq_r, ddq_r)
        return np.asarray(Y).reshape(self.robot.nv, -1)[:, self.columns]  # (10,) for nv = 1

    def derivatives(
        self, q: np.ndarray, dq: np.ndarray, dq_r: np.ndarray, ddq_r: np.ndarray, theta: Any
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """∂(Y θ)/∂(q, q̇, q̇_r, q̈_r), (nv, nv) each, where Y θ = RNEA(q, q̇_r, q̈_r) of the robot
        (θ its parameters: the ideal-adaptation loop): Pinocchio's RNEA derivatives, ∂/∂q̇ = 0.
        Raises :class:`NoClosedForm` where Y θ is not the robot's RNEA (another estimate)."""
        model, data = self.robot.model, self.robot.data
        own = pin.rnea(model, data, q, dq_r, ddq_r)
        if not np.allclose(self(q, dq, dq_r, ddq_r).dot(theta), own, rtol=1e-9, atol=1e-9):
            raise NoClosedForm("the adaptive law's closed form is taken at theta_hat = theta")
        dRq, dRv, B = rnea_derivatives(self.robot, q, dq_r, ddq_r)
        return dRq, np.zeros_like(dRq), dRv, B


@dataclass(frozen=True, kw_only=True, eq=False)
class SlotineLi:
    """Slotine–Li adaptive control (report §8.2; Siciliano et al. §8.5.6).

    .. math::
        \\dot q_r = \\dot q_d + \\Lambda (q_d - q), \\qquad \\sigma = \\dot q_r - \\dot q,

        \\tau = Y(q, \\dot q, \\dot q_r, \\ddot q_r)\\,\\hat\\theta + K_D \\sigma, \\qquad
        \\dot{\\hat\\theta} = \\Gamma\\, Y^T \\sigma

    The update law is the report's form, Γ = diag(γ1, γ2, γ3) multiplying Yᵀσ (Siciliano
    writes K_θ⁻¹ for our Γ). With V = ½σᵀBσ + ½θ̃ᵀΓ⁻¹θ̃, V̇ = −σᵀ(K_D + F)σ ≤ 0: σ → 0, so
    q → q_d; θ̂ → θ only where the reference excites Y persistently.

    Attributes:
        regressor: Y, see :class:`Regressor`.
        Lambda: [1/s], (nv, nv), symmetric positive definite.
        KD: [N s/m or N m s/rad], (nv, nv), symmetric positive semi-definite.
        Gamma: adaptation gain, (p, p), symmetric positive semi-definite (units of θ² per
            N m·rad/s·s: θ̂̇ = Γ Yᵀ σ).
    """

    regressor: Any
    Lambda: Any
    KD: Any
    Gamma: Any

    #: Number of joints (the regressor's rows).
    nv: int = field(init=False)
    #: Number of estimated parameters (the regressor's columns).
    p: int = field(init=False)

    def __post_init__(self) -> None:
        nv, p = int(self.regressor.nv), len(self.regressor.parameter_names)
        object.__setattr__(self, "nv", nv)
        object.__setattr__(self, "p", p)
        object.__setattr__(self, "Lambda", gain_matrix("Lambda", self.Lambda, nv, positive=True))
        object.__setattr__(self, "KD", gain_matrix("KD", self.KD, nv))
        object.__setattr__(self, "Gamma", gain_matrix("Gamma", self.Gamma, p))

    def torque(
        self, state: RobotState, reference: JointReference, theta_hat: Any, *old: Any
    ) -> AdaptiveTorque:
        """τ [N or N m] (nv,), the estimate's rate θ̂̇ (p,) and σ (nv,) for the state, the
        reference (q_d, q̇_d, q̈_d) and the estimate θ̂ (p,).

        The law reads the state's q and q̇ only: Y is the regressor's.
        """
        if not isinstance(state, RobotState):
            names = ("q", "dq", "q_d", "dq_d", "ddq_d", "theta_hat")
            given = old_arguments(
                self, names, (state, reference, theta_hat, *old), 6, "state, reference, theta_hat"
            )
            nv = self.nv  # the state's q and q̇ are all the law reads of it
            state = SimpleNamespace(  # type: ignore[assignment]
                q=_validate.vector("q", given["q"], nv), dq=_validate.vector("dq", given["dq"], nv)
            )
            reference = JointReference(given["q_d"], given["dq_d"], given["ddq_d"])
            theta_hat = given["theta_hat"]
        theta_hat = _validate.vector("theta_hat", theta_hat, self.p)
        q, dq = state.q, state.dq
        q_d, dq_d, ddq_d = reference
        dq_r = dq_d + self.Lambda.dot(q_d - q)
        ddq_r = ddq_d + self.Lambda.dot(dq_d - dq)
        sigma = dq_r - dq
        Y = self.regressor(q, dq, dq_r, ddq_r)
        tau = Y.dot(theta_hat) + self.KD.dot(sigma)
        return AdaptiveTorque(tau, self.Gamma.dot(Y.T.dot(sigma)), sigma)

    def torque_derivatives(
        self, state: RobotState, reference: JointReference, theta_hat: Any
    ) -> TorqueDerivatives:
        """∂τ/∂(q, q̇, q_d, q̇_d, q̈_d) of τ = Y θ̂ + K_D σ at the estimate θ̂, by the chain rule
        through q̇_r, q̈_r and σ (∂q̇_r/∂q = −Λ, ∂q̈_r/∂q̇ = −Λ, ∂σ/∂q = −Λ, ∂σ/∂q̇ = −I) with
        the regressor's ``derivatives`` of Y θ̂ (:class:`NoClosedForm` without)."""
        derivatives = getattr(self.regressor, "derivatives", None)
        if derivatives is None:
            raise NoClosedForm(f"{type(self.regressor).__name__} has no derivatives")
        q, dq = state.q, state.dq
        q_d, dq_d, ddq_d = reference
        Lambda, KD = self.Lambda, self.KD
        dq_r = dq_d + Lambda.dot(q_d - q)
        ddq_r = ddq_d + Lambda.dot(dq_d - dq)
        Y_q, Y_dq, Y_r, Y_rr = derivatives(q, dq, dq_r, ddq_r, theta_hat)
        to_q_d = (Y_r + KD) @ Lambda
        reference_part = (to_q_d, Y_r + Y_rr @ Lambda + KD, Y_rr)
        return TorqueDerivatives(
            Y_q - to_q_d, Y_dq - Y_rr @ Lambda - KD, np.zeros((self.nv, 3)), reference_part
        )

    def equilibrium(self, loop: Any) -> tuple[np.ndarray, str]:
        """q* = q_d: the loop with θ̂ frozen at θ (the ideal adaptation)."""
        return np.asarray(loop.set_point, float), "q* = q_d (theta_hat frozen at theta)"

    def gains(self) -> dict[str, Any]:
        """The law's name, gains and parameter names for the result's JSON."""
        return {
            "law": "tau = Y(q, dq, dq_r, ddq_r) theta_hat + KD sigma, sigma = dq_r - dq, "
            "dq_r = dq_d + Lambda (q_d - q), d(theta_hat)/dt = Gamma Y^T sigma",
            "Lambda": self.Lambda,
            "KD": self.KD,
            "Gamma": self.Gamma,
            "parameters": list(self.regressor.parameter_names),
        }


class AdaptiveTracking:
    """Binds :class:`SlotineLi` to a reference and holds the estimate θ̂ (the law's state).

    θ̂ starts at ``theta0`` on :meth:`reset` and is integrated once per sample by forward
    Euler over the time since the previous sample (θ̂_k+1 = θ̂_k + Δt Γ Yᵀ σ_k); the torque at
    sample k uses θ̂_k. Logs ``q_d``, ``dq_d``, ``ddq_d``, ``theta_hat`` (p,) and ``sigma``.
    """

    def __init__(self, law: SlotineLi, reference: Trajectory, theta0: Sequence[float]) -> None:
        self.law = law
        self.reference = reference
        self.theta0 = tuple(_validate.vector("theta0", theta0, law.p).tolist())
        self._sampled: SampledReference | None = None
        self.reset(np.zeros(0))

    def reset(self, sample_times: np.ndarray) -> None:
        """θ̂ back to θ̂0; the reference sampled at every time of the run."""
        self._theta_hat = np.array(self.theta0, dtype=float)
        self._rate = np.zeros_like(self._theta_hat)
        self._t_prev: float | None = None
        self._sampled = SampledReference(self.reference, JointReference, sample_times, self.law.nv)
        self._theta_log: list[np.ndarray] = []
        self._sigma_log: list[np.ndarray] = []

    def command(self, t: float, state: RobotState) -> np.ndarray:
        """θ̂ advanced to t [s], then τ for the state; θ̂ and σ kept for :meth:`signals`."""
        if self._t_prev is not None:
            self._theta_hat = self._theta_hat + (t - self._t_prev) * self._rate
        self._t_prev = t
        tau, self._rate, sigma = self.law.torque(
            state, self._sampled.at(t), self._theta_hat  # type: ignore[union-attr]
        )
        self._theta_log.append(self._theta_hat)  # replaced each sample, never changed
        self._sigma_log.append(sigma)
        return tau

    def signals(self) -> dict[str, np.ndarray]:
        """q_d, q̇_d, q̈_d (N, nv), θ̂ (N, p) and σ (N, nv) of the samples run since reset."""
        q_d, dq_d, ddq_d = self._sampled.table  # type: ignore[union-attr]
        p, nv = self.law.p, self.law.nv
        return {
            "q_d": q_d,
            "dq_d": dq_d,
            "ddq_d": ddq_d,
            "theta_hat": np.array(self._theta_log, dtype=float).reshape(-1, p),
            "sigma": np.array(self._sigma_log, dtype=float).reshape(-1, nv),
        }
