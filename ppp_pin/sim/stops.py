"""The end stops of ``joint_limits="stop"`` and the joint-limit policies of a run.

End stops (``"stop"``). Let E be the rows e_iᵀ of the joints at a stop (q_i on its limit,
within 1e-9) and S = diag(s_i), s_i = +1 at a lower stop and −1 at an upper one (the direction
away from the stop). The stops push the joints away only: the constrained dynamics is

.. math:: B \\ddot q + n = \\tau + E^T S \\mu, \\qquad
          w = S E \\ddot q \\ge 0, \\quad \\mu \\ge 0, \\quad w^T \\mu = 0

(n = C q̇ + F_v q̇ + F_s sign q̇ + g + J_Pᵀ h_e). With the free acceleration
q̈₀ = B⁻¹(τ − n), q̈ = q̈₀ + B⁻¹EᵀSμ and the Delassus matrix D = S E B⁻¹ Eᵀ S (positive
definite), μ solves the linear complementarity problem w = S E q̈₀ + D μ: its active set is
found exactly, by trying the joints pressed into their stops first and then every other
subset (a P-matrix LCP has one solution; nv is small). A joint held this way keeps
q̈_i = 0, q̇_i = 0 and q_i on its limit; a torque that pulls it away gives μ_i = 0 and
releases it. The set of joints at a stop is fixed over a step and μ is solved at every
evaluation of q̈ (each of RK4's four stages, Euler's one).

An arrival: a step that ends beyond a stop puts the joints beyond it back on their limits
by the projection in B's metric, q⁺ = q + B⁻¹Eᵀ(E B⁻¹ Eᵀ)⁻¹(q_lim − E q) (to first order
in dt, where the joints would be had they been stopped at the instant of contact), and an
inelastic impulse P = EᵀSμ_P, the same LCP on velocities (w = S E q̇ + D μ_P ≥ 0), stops
the joints moving into their stops:

.. math:: \\dot q^+ = \\dot q - B^{-1} E^T (E B^{-1} E^T)^{-1} E \\dot q

for the joints E whose impulse is active. It leaves the generalized momentum (B q̇)_j of
every other joint unchanged and never adds energy: T⁺ = T − ½ (Eq̇)ᵀ(E B⁻¹ Eᵀ)⁻¹(E q̇).
On a diagonal B (the PPP) this is the old rule: the joint is put on its limit, its velocity
into the limit zeroed, the other joints untouched.

The reaction is recorded per joint, ``stop_reaction`` [N or N m], over the step that starts
at t (as τ): EᵀSμ averaged with the integrator's weights, plus an arrival's impulse / dt.

:class:`EndStops` acts after each step (the projection, the arrival's impulse, the joints held
over the next step), :func:`unilateral` solves the LCP, :class:`LimitMonitor` applies the
``"stop"``, ``"record"`` and ``"error"`` policies (the events, the error).
"""

from __future__ import annotations

import itertools
from typing import Any

import numpy as np
import pinocchio as pin

from ppp_pin.errors import SimulationError
from ppp_pin.robot import Robot
from ppp_pin.sim.result import LimitEvent

__all__ = ["LIMIT_TOLERANCE", "EndStops", "LimitMonitor", "unilateral", "within"]

#: How far beyond a limit [m or rad] a joint counts as at it (and as beyond it past that).
LIMIT_TOLERANCE = 1e-9


def within(values: np.ndarray, bounds: tuple[tuple[float, float], ...]) -> bool:
    """Whether every value is within its (low, high) bounds (False for NaN): the per-step
    screens of the saturation, the ``"stop"`` end stops and a runaway q̇. (Loops in floats:
    twice as fast as ``all`` over a generator for a few joints.)"""
    for value, (low, high) in zip(values.tolist(), bounds):  # noqa: SIM110
        if not low <= value <= high:
            return False
    return True


def unilateral(
    B: np.ndarray, joints: list[int], signs: np.ndarray, pressed: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The stops' reaction μ ≥ 0 on ``joints`` (sign s_i: +1 pushes up, −1 down) for the free
    rates ``pressed`` = S E v₀ (accelerations or velocities; < 0: into the stop).

    Solves the LCP w = S E v₀ + D μ ≥ 0, μ ≥ 0, wᵀμ = 0 with D = S E B⁻¹ Eᵀ S exactly, by its
    active set: the joints pressed first, then every subset by size (D is positive definite,
    so exactly one set solves it).

    Returns:
        μ (m,), the response B⁻¹ Eᵀ S (nv, m) (v = v₀ + B⁻¹EᵀS μ) and the active set (m,).
    """
    m = len(joints)
    response = np.linalg.inv(B)[:, joints] * signs  # B⁻¹ Eᵀ S
    delassus = response[joints] * signs[:, None]  # S E B⁻¹ Eᵀ S
    if m == 1:  # one stop, pressed: μ = −w₀ / D
        return -pressed / delassus[0], response, np.ones(1, dtype=bool)
    tolerance = 1e-12 * float(np.abs(pressed).max())
    first = tuple(np.flatnonzero(pressed < 0.0).tolist())
    sets = itertools.chain(
        (first,),
        (c for size in range(1, m + 1) for c in itertools.combinations(range(m), size)),
    )
    for chosen in sets:
        active = list(chosen)
        mu = np.zeros(m)
        mu[active] = np.linalg.solve(delassus[np.ix_(active, active)], -pressed[active])
        if mu.min() >= 0.0 and (pressed + delassus @ mu).min() >= -tolerance:
            mask = np.zeros(m, dtype=bool)
            mask[active] = True
            return mu, response, mask
    raise SimulationError(  # unreachable for a positive definite B: the LCP has a solution
        f"no end-stop reaction solves the joints {joints} at rates {pressed.tolist()}"
    )


class EndStops:
    """The ``"stop"`` policy's end stops after a step: the projection of the joints beyond a
    stop, the arrival's impulse, and the joints held over the next step (module docstring)."""

    def __init__(self, robot: Robot, monitor: LimitMonitor, plant: Any) -> None:
        """``plant``: the simulator's plant, whose held joints (``held``, ``held_signs``) these
        stops set, and whose ``stage`` and ``dt`` they use."""
        self.lower, self.upper = monitor.lower, monitor.upper
        self.lower_tol, self.upper_tol = monitor.lower_tol, monitor.upper_tol
        self.near_lower = self.lower + LIMIT_TOLERANCE
        self.near_upper = self.upper - LIMIT_TOLERANCE
        self.monitor, self.plant, self.dt = monitor, plant, plant.dt
        #: The per-step screen: a state within these bounds touches no stop.
        self.inner = tuple(zip(self.near_lower.tolist(), self.near_upper.tolist()))
        self.columns = np.eye(robot.nv)  # the columns e_i of Eᵀ
        #: row -> (kinetic energy [J], q) of the state its step reached before the stops acted
        #: (the evidence :func:`ppp_pin.envelope.check` weighs with the logged rows').
        self.before: dict[int, tuple[float, np.ndarray]] = {}
        self.model, self.data = robot.model, robot.model.createData()

    def after_step(
        self, row: int, t: float, q: np.ndarray, dq: np.ndarray, reaction: np.ndarray
    ) -> None:
        """Put the joints beyond a stop on it, stop the ones moving into one (the impulse / dt
        added to ``reaction``) and set the plant's held joints for the next step; the kinetic
        energy of the state before, where they act, goes to :attr:`before` [row]."""
        self.monitor.check(t, q, dq)  # the events, from the state before the stops act
        stage = self.plant.stage
        beyond = np.flatnonzero((q < self.lower_tol) | (q > self.upper_tol))
        before = (pin.computeKineticEnergy(self.model, self.data, q, dq), q.copy())
        if beyond.size:
            self.before[row] = before
            limit = np.where(q[beyond] < self.lower[beyond], self.lower[beyond], self.upper[beyond])
            response = np.linalg.solve(stage.update(q, dq, check=False).B, self.columns[:, beyond])
            q += response @ np.linalg.solve(response[beyond], limit - q[beyond])  # B⁻¹Eᵀ(EB⁻¹Eᵀ)⁻¹
            q[beyond] = limit
        at_lower, at_upper = q <= self.near_lower, q >= self.near_upper
        touching = np.flatnonzero(at_lower | at_upper)
        signs = np.where(at_lower[touching], 1.0, -1.0)
        joints = touching.tolist()
        pressed = signs * dq[joints]
        if joints and pressed.min() < 0.0:
            B = stage.update(q, dq, check=False).B
            mu, response, active = unilateral(B, joints, signs, pressed)
            self.before[row] = before
            dq += response @ mu
            dq[[j for j, on in zip(joints, active) if on]] = 0.0
            reaction[joints] += signs * mu / self.dt
            pressed = signs * dq[joints]
        staying = pressed <= 0.0  # a joint leaving its stop is free
        self.plant.held = touching[staying].tolist()
        self.plant.held_signs = signs[staying]


class LimitMonitor:
    """Joint-limit policy: per step for ``"stop"`` (screened by :func:`within` with
    :attr:`EndStops.inner`), on blocks of logged rows for ``"error"``, on the whole log after
    the run for ``"record"``."""

    def __init__(self, robot: Robot, policy: str) -> None:
        self.names = robot.joint_names
        self.lower = robot.q_lower
        self.upper = robot.q_upper
        self.policy = policy
        self.events: dict[tuple[int, str], list[float]] = {}
        self.bounded = bool(robot.nq == robot.nv)
        self.lower_tol = self.lower - LIMIT_TOLERANCE
        self.upper_tol = self.upper + LIMIT_TOLERANCE
        self.per_step = self.bounded and policy == "stop"

    def _error(self, t: float, q: np.ndarray, index: int, side: str) -> SimulationError:
        limit = self.lower[index] if side == "lower" else self.upper[index]
        return SimulationError(
            f"joint {self.names[index]!r} left its range at t = {t:.4f} s: "
            f"q = {q[index]:.6g} beyond the {side} limit {limit:.6g} "
            f"(range [{self.lower[index]:.6g}, {self.upper[index]:.6g}]); "
            f"use joint_limits='stop' or 'record' to go on"
        )

    def check(self, t: float, q: np.ndarray, dq: np.ndarray) -> None:
        if not self.bounded:
            return
        below = q < self.lower_tol
        above = q > self.upper_tol
        if not (below.any() or above.any()):
            return
        for index in np.flatnonzero(below | above):
            side = "lower" if below[index] else "upper"
            limit = self.lower[index] if side == "lower" else self.upper[index]
            if self.policy == "error":
                raise self._error(t, q, index, side)
            event = self.events.setdefault((int(index), side), [t, q[index], limit])
            worse = q[index] < event[1] if side == "lower" else q[index] > event[1]
            if worse:
                event[1] = q[index]

    def outside(self, q_rows: np.ndarray) -> np.ndarray:
        """Per row of ``q_rows``, whether a joint is beyond its limits (the rows' policy check)."""
        if not self.bounded or self.policy != "error":
            return np.zeros(len(q_rows), dtype=bool)
        return ((q_rows < self.lower_tol) | (q_rows > self.upper_tol)).any(axis=1)

    def error_at(self, t: float, q: np.ndarray) -> SimulationError:
        """The ``"error"`` policy's exception for the state q at time t."""
        index = int(np.flatnonzero((q < self.lower_tol) | (q > self.upper_tol))[0])
        return self._error(t, q, index, "lower" if q[index] < self.lower_tol[index] else "upper")

    def record(self, t: np.ndarray, q_rows: np.ndarray, dt: float) -> None:
        """The ``"record"`` events of a whole run from its logged rows (row 0, q0, excluded).

        The same events as a per-step check after each step would record: first time
        t_(r-1) + dt, the worst value beyond the limit.
        """
        if not self.bounded or self.policy != "record":
            return
        for index in range(q_rows.shape[1]):
            column = q_rows[1:, index]
            for side, beyond in (
                ("lower", column < self.lower_tol[index]),
                ("upper", column > self.upper_tol[index]),
            ):
                rows = np.flatnonzero(beyond)
                if rows.size:
                    limit = self.lower[index] if side == "lower" else self.upper[index]
                    worst = column[rows].min() if side == "lower" else column[rows].max()
                    self.events[(index, side)] = [float(t[rows[0]]) + dt, worst, limit]

    def result(self) -> tuple[LimitEvent, ...]:
        return tuple(
            LimitEvent(self.names[index], float(t), float(worst), float(limit), side)
            for (index, side), (t, worst, limit) in sorted(self.events.items())
        )
