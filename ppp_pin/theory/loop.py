"""The closed loop of a robot under a law at one set point: its vector field f(X), the state
layout, and the loop of an experiment's configuration (:func:`config_loop`).

State X = (q, q̇, c), c the law's own states (``loop_states``); f as in
:mod:`ppp_pin.theory.response`. Nothing here knows the experiment catalogue: a configuration
brings its own closed-loop model (``config.loop(robot)``, ``config.analysed``).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ppp_pin.control.references import JointReference, TaskReference
from ppp_pin.errors import InvalidArgumentError
from ppp_pin.robot import Robot
from ppp_pin.sim.environment import ElasticPlane
from ppp_pin.state import RobotState, task_dimension

__all__ = ["ClosedLoop", "config_loop", "covers", "numerical_jacobian", "task_vector"]


@dataclass(eq=False)
class ClosedLoop:
    """A robot under a law at one set point: the closed-loop vector field f(X) and what it needs.

    State X = (q [m or rad] (nv), q̇ (nv), c) with the controller states c the law gives by its
    ``loop_states(loop)`` (``states``; none for a law without): for the admittance c = (z̃, ż̃)
    (m each), z̃ = x_d − x_t; for force control c = ξ with x_I = x_I0 + U ξ [m], U an
    orthonormal basis of the directions K_I (f_d − f_e) can take. The output is q for a law
    without a ``task`` (joint laws), x_e for a task law.

    Attributes:
        robot: the plant.
        law: the control law (its ``torque(state, reference)`` is called as it is; its
            ``torque_derivatives``, ``equilibrium``, ``error_dynamics`` and ``loop_states``
            where it has them, :mod:`ppp_pin.control.linear`).
        set_point: q_d (joint laws) or x_d (task laws; for parallel force control x_d, else
            None) [m or rad].
        environment: the contact plane or None.
        f_d: desired force [N] (m,), force laws only.
        x_I0: the force integrator's initial value [m] (m,), force laws only.
        theta_hat: the frozen estimate θ̂ of an adaptive law.
        q_start: initial q of the run (its X0 has q̇ = 0, z̃ = 0, ξ = 0).
        dt, duration, integrator, joint_limits: the run's settings.
        torque_limit: saturation per joint [N or N m] (nv,), inf for none.
        time_varying: a note when the experiment's reference moves (the loop is then its
            final set point), else None.
        frequency: ω [rad/s] of a sinusoidal set point the law reads as q_d alone (joint PD):
            the analysis then gives the loop's frequency response there.
        notes: notes of the set-up.
    """

    robot: Robot
    law: Any
    set_point: np.ndarray | None
    q_start: np.ndarray
    environment: ElasticPlane | None = None
    f_d: np.ndarray | None = None
    x_I0: np.ndarray | None = None
    theta_hat: np.ndarray | None = None
    dt: float = 1e-3
    duration: float = 1.0
    integrator: str = "euler"
    joint_limits: str = "stop"
    torque_limit: np.ndarray | None = None
    time_varying: str | None = None
    frequency: float | None = None
    notes: list[str] = field(default_factory=list)

    def __post_init__(self) -> None:
        nv = self.robot.nv
        if self.torque_limit is None:
            self.torque_limit = np.full(nv, np.inf)
        self.torque_limit = np.broadcast_to(np.asarray(self.torque_limit, float), (nv,)).copy()
        self.q_start = np.asarray(self.q_start, dtype=float)
        for name in ("f_d", "x_I0"):
            if getattr(self, name) is not None:
                setattr(self, name, np.asarray(getattr(self, name), float))
        self.task = getattr(self.law, "task", None)
        self.m = task_dimension(self.task) if self.task else nv
        loop_states = getattr(self.law, "loop_states", None)
        self.states = None if loop_states is None else loop_states(self)
        self.nc = 0 if self.states is None else self.states.size
        self.n = 2 * nv + self.nc

    # --- state layout ---

    def rows(self, of_states: str) -> np.ndarray:
        """The mask over X of the law's states marked ``of_states`` ("position" or "rest")."""
        mask = np.zeros(self.n, bool)
        if self.states is not None:
            mask[2 * self.robot.nv :] = getattr(self.states, of_states)
        return mask

    @property
    def position_rows(self) -> np.ndarray:
        """Rows integrated with the new velocity (q, z̃): the mask S_P of the discrete map."""
        mask = self.rows("position")
        mask[: self.robot.nv] = True
        return mask

    @property
    def velocity_rows(self) -> np.ndarray:
        """Rows advanced by forward Euler from X_k (q̇, ż̃, ξ): the mask S_V."""
        return ~self.position_rows

    def state_names(self) -> list[str]:
        """A name per state coordinate."""
        joints = list(self.robot.joint_names)
        names = [f"q:{j}" for j in joints] + [f"dq:{j}" for j in joints]
        return names + ([] if self.states is None else list(self.states.names))

    def split(self, X: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        nv = self.robot.nv
        return X[:nv], X[nv : 2 * nv], X[2 * nv :]

    # --- the loop's pieces ---

    def contact_force(self, q: np.ndarray) -> np.ndarray:
        """h_e(q) [N] (3,): the plane's force at the end effector of q (zeros out of contact)."""
        if self.environment is None:
            return np.zeros(3)
        return self.environment.force(RobotState(self.robot, q).position)

    def law_input(self, X: np.ndarray) -> tuple[RobotState, Any]:
        """The law's state (q, q̇, h_e(q)) and reference at X: the set point q_d or x_d, or
        the reference the law's internal states c give (its ``loop_states``)."""
        q, dq, c = self.split(X)
        state = RobotState(self.robot, q, dq, self.contact_force(q))
        if self.states is not None:
            return state, self.states.reference(task_vector(state.h_e, self.m), c)
        if self.task is None:
            return state, JointReference(self.set_point)
        return state, TaskReference(self.set_point)

    @property
    def estimate(self) -> tuple[np.ndarray, ...]:
        """The law's extra argument: (θ̂,) for an adaptive law, else ()."""
        return () if self.theta_hat is None else (self.theta_hat,)

    def torque(self, X: np.ndarray) -> np.ndarray:
        """τ_law [N or N m] (nv,) at X, from the law itself."""
        out = self.law.torque(*self.law_input(X), *self.estimate)
        return np.asarray(out if self.theta_hat is None else out.tau)

    def field(self, X: np.ndarray) -> np.ndarray:
        """f(X) = (q̇, q̈, ċ): the closed loop's vector field (module docstring)."""
        q, dq, c = self.split(X)
        state = RobotState(self.robot, q, dq, self.contact_force(q))
        out = [dq, state.forward_dynamics(self.torque(X))]
        if self.states is not None:
            out.append(self.states.rate(task_vector(state.h_e, self.m), c))
        return np.concatenate(out)

    def output(self, X: np.ndarray) -> np.ndarray:
        """y: q for joint laws, the end-effector position x_e [m] for task laws."""
        q = self.split(X)[0]
        if self.task is None:
            return q.copy()
        return RobotState(self.robot, q).position.copy()

    def start(self) -> np.ndarray:
        """X0 of the run: (q_start, q̇ = 0, z̃ = 0 or ξ = 0, i.e. x_I = x_I0)."""
        X0 = np.zeros(self.n)
        X0[: self.robot.nv] = self.q_start
        return X0


def task_vector(force: np.ndarray, m: int) -> np.ndarray:
    """h_A of a 3-vector: itself (m = 3) or padded with zero moments (m = 6)."""
    return force if m == 3 else np.concatenate([force, np.zeros(m - 3)])



def numerical_jacobian(
    function: Callable[[np.ndarray], np.ndarray], X: np.ndarray, step: float = 1e-6
) -> np.ndarray:
    """∂function/∂X by central differences, step ``step`` · max(1, |X_i|) per coordinate."""
    X = np.asarray(X, dtype=float)
    columns = []
    for i in range(X.size):
        h = step * max(1.0, abs(X[i]))
        plus, minus = X.copy(), X.copy()
        plus[i] += h
        minus[i] -= h
        columns.append((function(plus) - function(minus)) / (2 * h))
    return np.column_stack(columns)


def config_loop(config: Any, robot: Robot | None = None, name: str = "") -> ClosedLoop:
    """The :class:`ClosedLoop` of an experiment's configuration ``config`` (e.g. the
    ``config`` of an :class:`~ppp_pin.experiments.ExperimentResult`: the loop of the very
    run), on ``robot`` for a set-up derived for it (its ``config.robot`` set; None: the robot
    the configuration names), with the run's step, duration, integrator, joint limits and
    torque limits.

    Raises:
        InvalidArgumentError: a configuration the analysis does not cover (not ``analysed``).
    """
    if not covers(config):
        raise InvalidArgumentError(
            f"no analysis for experiment {name!r} ({type(config).__name__}): its "
            "configuration has no closed-loop model (analysed = False)"
        )
    loop = config.loop(robot if config.robot else None)
    loop.dt, loop.duration = config.dt, config.duration
    loop.integrator, loop.joint_limits = config.integrator, config.joint_limits
    from ppp_pin.sim import torque_limits

    loop.torque_limit = torque_limits(loop.robot, config.simulation_settings())
    return loop


def covers(config: Any) -> bool:
    """Whether :func:`config_loop` has a loop for ``config`` (an experiment's configuration,
    e.g. ``result.config``: its ``analysed``), without building any other."""
    return bool(getattr(config, "analysed", False))
