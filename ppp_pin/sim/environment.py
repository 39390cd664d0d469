"""An elastic, one-sided environment: the contact plane of report sections 11-15.

The plane passes through the rest position x_r with outward normal n pointing into the
environment. While the end effector penetrates it, n·(x_e − x_r) > 0, the force the end
effector exerts on the environment is

.. math:: h_e = K \\, \\big(n^T (x_e - x_r)\\big) \\, n

and zero otherwise (report §11: h_e = K x_{r,e}). The environment pushes back with −h_e.
For the PPP the contact direction is y: n = (0, 1, 0).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from ppp_pin import _validate
from ppp_pin.errors import NonFiniteError, SingularMatrixError

__all__ = ["ElasticPlane", "force_balance", "spring_balance"]


@dataclass(frozen=True)
class ElasticPlane:
    """A linear spring of stiffness K [N/m] along the unit normal n, acting only in contact.

    Attributes:
        stiffness: K [N/m], > 0.
        normal: unit normal n pointing into the environment, (3,).
        rest_position: a point x_r [m] of the undeformed plane, (3,).
    """

    stiffness: float
    normal: tuple[float, float, float]
    rest_position: tuple[float, float, float]

    def __post_init__(self) -> None:
        _validate.positive_scalar("stiffness", self.stiffness)
        normal = _validate.vector("normal", self.normal, 3)
        norm = float(np.linalg.norm(normal))
        if norm < 1e-12:
            raise ValueError("normal must be a non-zero 3-vector")
        object.__setattr__(self, "normal", tuple(float(v) for v in normal / norm))
        rest = _validate.vector("rest_position", self.rest_position, 3)
        object.__setattr__(self, "rest_position", tuple(float(v) for v in rest))
        object.__setattr__(self, "stiffness", float(self.stiffness))
        object.__setattr__(self, "_n", normal / norm)
        object.__setattr__(self, "_xr", rest)

    @property
    def n(self) -> np.ndarray:
        """The unit normal as an array, (3,)."""
        return np.array(self.normal)

    def penetration(self, x: Any) -> float:
        """n·(x − x_r) [m]: positive while the end effector is inside the environment."""
        return float(self._n @ (np.asarray(x, dtype=float) - self._xr))  # type: ignore[attr-defined]

    def force(self, x: Any) -> np.ndarray:
        """h_e [N], (3,): the force the end effector at x [m] exerts on the environment."""
        force = self.contact_force(x)
        return np.zeros(3) if force is None else force

    def contact_force(self, x: Any) -> np.ndarray | None:
        """h_e [N], (3,), at x [m] while in contact; None out of contact (n·(x − x_r) ≤ 0).

        The simulator calls this at every sample with the end-effector position: the depth
        is computed in Python floats from the components of x (a float (3,) array is used as
        it is; anything else is checked as a 3-vector), and a non-finite x, which makes the
        depth non-finite, is refused.
        """
        if type(x) is not np.ndarray or x.shape != (3,):
            x = _validate.vector("x", x, 3)
        (x0, x1, x2), (n0, n1, n2), (r0, r1, r2) = x.tolist(), self.normal, self.rest_position
        depth = n0 * (x0 - r0) + n1 * (x1 - r1) + n2 * (x2 - r2)
        if not math.isfinite(depth):
            raise NonFiniteError(f"x must be finite, got {x.tolist()}")
        if depth <= 0.0:
            return None
        return (self.stiffness * depth) * self._n  # type: ignore[attr-defined]

    def to_dict(self) -> dict[str, Any]:
        """JSON form: ``stiffness`` [N/m], ``normal``, ``rest_position`` [m]."""
        return {
            "stiffness": self.stiffness,
            "normal": list(self.normal),
            "rest_position": list(self.rest_position),
        }


def spring_balance(K_P: Any, x_d: Any, plane: ElasticPlane | None) -> np.ndarray:
    """x* [m], (3,): where a task-space spring K_P [N/m] (3, 3) to x_d [m] rests against the plane.

    The one spring-balance equilibrium of report §11-13 (compliance, impedance and, with the
    compliant frame's K_Pt, admittance), used by the experiments' predicted steady states, the
    closed-loop analysis and the verification. Free (x_d not beyond the plane,
    n·(x_d − x_r) ≤ 0, or no plane) x* = x_d. In contact the forces balance,
    K_P (x_d − x*) = K n nᵀ (x* − x_r), whence

    .. math:: x^* = x_d + (K_P + K n n^T)^{-1} K n n^T (x_r - x_d)
              = x_d - \\frac{K p}{1 + K n^T K_P^{-1} n} K_P^{-1} n,
              \\qquad p = n^T (x_d - x_r) > 0

    (Sherman-Morrison); x* stays in contact, n·(x* − x_r) = p / (1 + K nᵀK_P⁻¹n) > 0. When n is
    an eigenvector of K_P (a diagonal K_P and an axis-aligned wall, as in the report) only
    k_n = nᵀK_P n enters: nᵀx* = (k_n nᵀx_d + K nᵀx_r) / (k_n + K), and x* = x_d across n.

    Args:
        K_P: the spring's stiffness [N/m], (3, 3), symmetric positive definite (the position
            block of a pose task's gain).
        x_d: the spring's rest point [m], (3,).
        plane: the environment, or None (free motion).

    Raises:
        DimensionError: K_P not (3, 3) or x_d not (3,); NonFiniteError: a non-finite entry;
        SingularMatrixError: K_P + K n nᵀ singular (K_P not positive definite).
    """
    x_d = _validate.vector("x_d", x_d, 3)
    K_P = _validate.matrix("K_P", K_P, (3, 3))
    if plane is None or plane.penetration(x_d) <= 0.0:
        return x_d.copy()
    n, K = plane.n, plane.stiffness
    K_n = K * np.outer(n, n)
    try:
        return x_d + np.linalg.solve(K_P + K_n, K_n @ (np.asarray(plane.rest_position) - x_d))
    except np.linalg.LinAlgError as error:
        raise SingularMatrixError(
            f"K_P + K n n^T is singular (K_P = {K_P.tolist()}, K = {K} N/m, n = "
            f"{n.tolist()}): the spring balance needs a positive definite K_P"
        ) from error


def force_balance(held: Any, f_d: Any, plane: ElasticPlane) -> np.ndarray:
    """x* [m], (3,): the rest of force control (report §14-15) with desired force f_d [N], (3,).

    The integral action makes the contact force K n nᵀ (x* − x_r) equal f_d along n; across n
    the position loop holds its reference ``held`` [m], (3,) (x_I0 for §14, x_d + x_I0 for §15):

    .. math:: x^* = \\text{held} + \\big(n^T (x_r - \\text{held}) + n^T f_d / K\\big) n
    """
    held = _validate.vector("held", held, 3)
    n = plane.n
    x_r = np.asarray(plane.rest_position)
    return held + (n @ (x_r - held) + (n @ np.asarray(f_d, dtype=float)) / plane.stiffness) * n
