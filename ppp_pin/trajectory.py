"""Reference trajectories: multi-point cubic splines, sinusoids and set points.

Every trajectory is a frozen object called with a time t [s] that returns the position,
velocity and acceleration, each (m,): one joint or one Cartesian axis per component, each
planned independently (report sections 7, 10, 12, 13).

Multi-point cubic splines (Siciliano et al., *Robotics*, §4.2.1) pass through waypoints
q_0 … q_K at times t_0 … t_K with zero initial and final velocity. The intermediate
velocities are chosen by one of two rules:

- ``"continuous"`` (default): the velocities that make the acceleration continuous at every
  waypoint (Siciliano eq. 4.22, a tridiagonal system);
- ``"heuristic"``: v_k = 0 where the slopes of the two neighbouring segments change sign,
  otherwise their mean (Siciliano eq. 4.13).

Before t_0 the trajectory rests at q_0, after t_K at q_K.
"""

from __future__ import annotations

import bisect
from dataclasses import dataclass
from typing import Any

import numpy as np

__all__ = ["Constant", "CubicSpline", "Sinusoid", "Trajectory"]

VELOCITY_RULES = ("continuous", "heuristic")


class Trajectory:
    """Base of every reference: ``traj(t) -> (position, velocity, acceleration)``."""

    dim: int

    def __call__(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        raise NotImplementedError

    def sample(self, t: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Positions, velocities, accelerations at every time of ``t``, each (len(t), m).

        The same numbers as calling the trajectory at each time (the packaged trajectories
        compute them vectorised, with the same floating-point operations).
        """
        rows = [self(float(time)) for time in np.ravel(t)]
        return tuple(np.array([row[i] for row in rows]) for i in range(3))  # type: ignore[return-value]


def _interior_velocities(times: np.ndarray, points: np.ndarray, rule: str) -> np.ndarray:
    count = len(times)
    velocities = np.zeros_like(points)
    if count <= 2:
        return velocities
    durations = np.diff(times)
    slopes = np.diff(points, axis=0) / durations[:, None]
    if rule == "heuristic":
        for k in range(1, count - 1):
            before, after = slopes[k - 1], slopes[k]
            same_sign = np.sign(before) == np.sign(after)
            velocities[k] = np.where(same_sign, 0.5 * (before + after), 0.0)
        return velocities
    # Continuous accelerations: for k = 1 .. K-1,
    # T_k v_{k-1} + 2 (T_{k-1} + T_k) v_k + T_{k-1} v_{k+1}
    #   = 3 / (T_{k-1} T_k) [T_{k-1}^2 (q_{k+1} - q_k) + T_k^2 (q_k - q_{k-1})]
    n = count - 2
    system = np.zeros((n, n))
    rhs = np.zeros((n, points.shape[1]))
    for row, k in enumerate(range(1, count - 1)):
        t_prev, t_next = durations[k - 1], durations[k]
        system[row, row] = 2.0 * (t_prev + t_next)
        if row > 0:
            system[row, row - 1] = t_next
        if row < n - 1:
            system[row, row + 1] = t_prev
        rhs[row] = (3.0 / (t_prev * t_next)) * (
            t_prev**2 * (points[k + 1] - points[k]) + t_next**2 * (points[k] - points[k - 1])
        )
    velocities[1:-1] = np.linalg.solve(system, rhs)
    return velocities


@dataclass(frozen=True)
class CubicSpline(Trajectory):
    """A multi-point cubic spline per component through ``waypoints`` at ``times``.

    Attributes:
        times: strictly increasing waypoint times [s], (K+1,).
        waypoints: positions, (K+1, m) — or (K+1,) for one component.
        velocities: ``"continuous"`` or ``"heuristic"`` (module docstring).
    """

    times: tuple[float, ...]
    waypoints: tuple[tuple[float, ...], ...]
    velocities: str = "continuous"

    def __post_init__(self) -> None:
        times = np.asarray(self.times, dtype=float)
        points = np.asarray(self.waypoints, dtype=float)
        if points.ndim == 1:
            points = points[:, None]
        if times.ndim != 1 or len(times) < 2:
            raise ValueError(f"times must list at least two instants, got {self.times!r}")
        if points.shape[0] != len(times):
            raise ValueError(
                f"{len(times)} times but {points.shape[0]} waypoints (rows of waypoints)"
            )
        if not (np.all(np.isfinite(times)) and np.all(np.isfinite(points))):
            raise ValueError("times and waypoints must be finite")
        if np.any(np.diff(times) <= 0):
            raise ValueError(f"times must be strictly increasing, got {times.tolist()}")
        if self.velocities not in VELOCITY_RULES:
            raise ValueError(f"velocities must be one of {VELOCITY_RULES}, got {self.velocities!r}")
        velocities = _interior_velocities(times, points, self.velocities)
        durations = np.diff(times)[:, None]
        delta = np.diff(points, axis=0)
        v0, v1 = velocities[:-1], velocities[1:]
        a2 = (3.0 * delta / durations - 2.0 * v0 - v1) / durations
        a3 = (-2.0 * delta / durations + v0 + v1) / durations**2
        object.__setattr__(self, "times", tuple(times.tolist()))
        object.__setattr__(self, "waypoints", tuple(map(tuple, points.tolist())))
        object.__setattr__(self, "dim", points.shape[1])
        object.__setattr__(self, "_t", times)
        coefficients = np.stack([points[:-1], v0, a2, a3])
        object.__setattr__(self, "_coefficients", coefficients)
        object.__setattr__(self, "_segments", tuple(map(tuple, coefficients.transpose(1, 0, 2))))
        object.__setattr__(self, "_first", points[0])
        object.__setattr__(self, "_last", points[-1])

    @classmethod
    def per_axis(cls, times: Any, *axes: Any, velocities: str = "continuous") -> CubicSpline:
        """A spline from one waypoint list per component, e.g. ``per_axis(t, xs, ys, zs)``."""
        return cls(
            times=tuple(np.asarray(times, dtype=float).tolist()),
            waypoints=tuple(map(tuple, np.column_stack(axes).tolist())),
            velocities=velocities,
        )

    def __call__(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        times = self.times
        if t <= times[0]:
            return self._first.copy(), np.zeros(self.dim), np.zeros(self.dim)  # type: ignore[attr-defined]
        if t >= times[-1]:
            return self._last.copy(), np.zeros(self.dim), np.zeros(self.dim)  # type: ignore[attr-defined]
        k = bisect.bisect_right(times, t) - 1
        a0, a1, a2, a3 = self._segments[k]  # type: ignore[attr-defined]
        return self._polynomial(t - times[k], a0, a1, a2, a3)

    @staticmethod
    def _polynomial(
        s: Any, a0: np.ndarray, a1: np.ndarray, a2: np.ndarray, a3: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Position, velocity, acceleration of a segment at s = t − t_k (scalar or (N, 1))."""
        return (
            a0 + s * (a1 + s * (a2 + s * a3)),
            a1 + s * (2.0 * a2 + 3.0 * s * a3),
            2.0 * a2 + 6.0 * s * a3,
        )

    def sample(self, t: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        t = np.ravel(np.asarray(t, dtype=float))
        times = self._t  # type: ignore[attr-defined]
        k = np.clip(np.searchsorted(times, t, side="right") - 1, 0, len(times) - 2)
        a0, a1, a2, a3 = self._coefficients[:, k]  # type: ignore[attr-defined]
        position, velocity, acceleration = self._polynomial((t - times[k])[:, None], a0, a1, a2, a3)
        for outside, value in ((t <= times[0], self._first), (t >= times[-1], self._last)):  # type: ignore[attr-defined]
            position[outside] = value
            velocity[outside] = 0.0
            acceleration[outside] = 0.0
        return position, velocity, acceleration


@dataclass(frozen=True)
class Sinusoid(Trajectory):
    """q_d(t) = offset + amplitude sin(ω t + phase), per component (report §6: q_d = sin(ωt)).

    Attributes:
        amplitude: [m or rad], (m,).
        omega: angular frequency ω [rad/s], (m,) or scalar.
        offset: centre [m or rad], (m,).
        phase: [rad], (m,) or scalar.
    """

    amplitude: tuple[float, ...]
    omega: tuple[float, ...] | float = 1.0
    offset: tuple[float, ...] | float = 0.0
    phase: tuple[float, ...] | float = 0.0

    def __post_init__(self) -> None:
        amplitude = np.atleast_1d(np.asarray(self.amplitude, dtype=float))
        shape = amplitude.shape
        arrays = {
            "amplitude": amplitude,
            "omega": np.broadcast_to(np.asarray(self.omega, dtype=float), shape).copy(),
            "offset": np.broadcast_to(np.asarray(self.offset, dtype=float), shape).copy(),
            "phase": np.broadcast_to(np.asarray(self.phase, dtype=float), shape).copy(),
        }
        for key, value in arrays.items():
            if not np.all(np.isfinite(value)):
                raise ValueError(f"{key} must be finite, got {value.tolist()}")
            object.__setattr__(self, key, tuple(value.tolist()))
            object.__setattr__(self, f"_{key}", value)
        object.__setattr__(self, "dim", amplitude.size)

    def __call__(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        A, w = self._amplitude, self._omega  # type: ignore[attr-defined]
        angle = w * t + self._phase  # type: ignore[attr-defined]
        s, c = np.sin(angle), np.cos(angle)
        return self._offset + A * s, A * w * c, -A * w * w * s  # type: ignore[attr-defined]

    def sample(self, t: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        return self(np.ravel(np.asarray(t, dtype=float))[:, None])  # type: ignore[arg-type]


@dataclass(frozen=True)
class Constant(Trajectory):
    """A set point: position ``value``, zero velocity and acceleration."""

    value: tuple[float, ...]

    def __post_init__(self) -> None:
        value = np.atleast_1d(np.asarray(self.value, dtype=float))
        if not np.all(np.isfinite(value)):
            raise ValueError(f"value must be finite, got {value.tolist()}")
        object.__setattr__(self, "value", tuple(value.tolist()))
        object.__setattr__(self, "dim", value.size)
        object.__setattr__(self, "_value", value)

    def __call__(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        zero = np.zeros(self.dim)
        return self._value.copy(), zero, zero.copy()  # type: ignore[attr-defined]

    def sample(self, t: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        rows = np.ravel(t).size
        position = np.empty((rows, self.dim))
        position[:] = self._value  # type: ignore[attr-defined]
        return position, np.zeros((rows, self.dim)), np.zeros((rows, self.dim))
