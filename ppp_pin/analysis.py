"""Closed-loop analysis: the linear theory of an experiment beside its simulation (issue 15).

For a robot under one of the report's laws at a set point this module gives

1. the **equilibrium** the theory predicts (the law's ``equilibrium``): q* = q_d (joint
   laws), x_e* = x_d (task laws),
   K_p (q_d − q*) = g(q*) without gravity compensation, the springs in series
   K_P (x_d − x_e) = K n nᵀ (x_e − x_r) in contact (compliance §11, impedance §12, admittance
   §13 with K_Pt), f_e = f_d along the contact normal for the force laws (§14-15); for a
   tracking law its error dynamics (ë + K_d ė + K_p e = 0 for inverse dynamics), the loop then
   being analysed at the reference's final set point. The prediction is refined by Newton's
   method on the closed-loop vector field (the refinement and its residual are reported);
2. the **closed loop linearised** there, state X = (q − q*, q̇[, controller states]):

   .. math:: \\dot X = f(X), \\qquad f = \\big(\\dot q,\\;
             \\mathrm{ABA}(q, \\dot q, \\tau_{law}(q, \\dot q, c) - F_v \\dot q
             - J_P^T h_e(q)),\\; \\dot c\\big), \\qquad A = \\partial f / \\partial X

   twice: analytically (Pinocchio's ``computeABADerivatives`` for the plant, the contact
   stiffness K n nᵀ, and the law's own ``torque_derivatives``, written beside its torque in
   :mod:`ppp_pin.control`) and by central finite differences of f computed by calling the
   real ``law.torque(RobotState(...), ref)``; ``jacobian_check`` gives their difference. A law
   without ``torque_derivatives`` (one's own) gets the finite differences. Controller states c
   (the law's ``loop_states``): the admittance's compliant frame (z̃, ż̃) with z̃ = x_d − x_t
   [m, m/s], the force integrator's x_I [m] along the directions its rate K_I (f_d − f_e) can
   take (the others are constant), none otherwise; the adaptive estimate θ̂ is frozen at the
   true θ (the ideal-adaptation loop; said in the notes);
3. the continuous **eigenvalues** λ and **modes**: ω_n = |λ| [rad/s], ζ = −Re λ / |λ|, time
   constant −1/Re λ [s]; the 2 % settling time and overshoot predicted from the linear loop's
   response (rule of :func:`settling_time` and :func:`overshoot`);
4. the **sampled loop** as :func:`ppp_pin.sim.simulate` runs it: the torque held over each
   step dt (zero-order hold) and semi-implicit Euler, q̇_{k+1} = q̇_k + dt q̈_k,
   q_{k+1} = q_k + dt q̇_{k+1} (the admittance's Σ_t the same way, the force integrator by
   forward Euler), whose exact map for the linear loop is

   .. math:: X_{k+1} = \\Phi X_k, \\qquad \\Phi = (I + dt\\, S_P A)(I + dt\\, S_V A)

   with S_V selecting the velocity rows (q̇, ż̃, x_I) and S_P the position rows (q, z̃)
   (under RK4, the plant's rows by RK4 with the held torque, :func:`rk4_discrete_map`); its
   eigenvalues, spectral radius ρ(Φ) and the largest dt with ρ < 1 (bisection);
5. a python-control ``StateSpace`` (:meth:`Analysis.state_space`: input δ of the set point
   q_d, x_d or f_d, output q, x_e) and, for the force laws, the margins of the outer force loop
   L(s) = C_F(s) P(s) along the normal, C_F = K_F + K_I / s.

``valid`` says whether the linear prediction of settling and overshoot should hold for the
run; ``notes`` say why not (torque saturation, joint limits, contact switching, a time-varying
reference, the frozen adaptive estimate).

Rules (the same for the prediction and for a run, :func:`compare`): the output error is
e(t) = y(t) − y* with y = q [m or rad] for joint laws and y = x_e [m] for task laws; the 2 %
settling time is the first sample after the last one where |e| > 0.02 |e(0)|; the overshoot
[%] is the largest excursion of a component beyond zero against its initial sign, over its
initial size. The prediction is the sampled linear loop's response Φ^k (X0 − X*) from the
run's start X0 = (q0, 0, 0).

Scope: the law derivative's closed form covers the joint laws, the adaptive law (at θ̂ = θ for
Pinocchio's regressor), and the position-task laws without redundancy at q̇ = 0 (every
equilibrium here);
for the arms' pose-task laws (ZYZ angles, damped inverse, null-space term) the Jacobian is
the finite-difference one and ``jacobian_check`` says so.

Any robot: ``analyze(name, robot=R, ee=FRAME)`` analyses the loop ``experiments.run(name,
robot=R)`` runs, R's plant under the set-up derived for it (:mod:`ppp_pin.experiments.derived`,
the configuration's ``law(robot)``); a family that does not fit R raises the
:class:`~ppp_pin.errors.ExperimentError` that says why and which robots fit.

>>> from ppp_pin import analysis
>>> result = analysis.analyze("joint_pd_gravity")
>>> [round(mode["zeta"], 3) for mode in result.modes][:1]
[0.718]
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, NamedTuple

import numpy as np
import pinocchio as pin

from ppp_pin.control.linear import NoClosedForm, jacobian_derivatives, transpose_product
from ppp_pin.control.references import ForceReference, JointReference, TaskReference
from ppp_pin.errors import InvalidArgumentError
from ppp_pin.jsonable import jsonable
from ppp_pin.robot import Robot
from ppp_pin.settling import BAND, settling_time
from ppp_pin.sim.environment import ElasticPlane
from ppp_pin.state import RobotState, task_dimension

__all__ = [
    "SETTLING_BAND",
    "Analysis",
    "AnalyticalUnavailable",
    "ClosedLoop",
    "Comparison",
    "Gains",
    "analysable",
    "analytical_jacobian",
    "analyze",
    "analyze_loop",
    "compare",
    "discrete_map",
    "experiment_loop",
    "force_loop_margin",
    "max_stable_dt",
    "numerical_jacobian",
    "overshoot",
    "pd_gains",
    "rk4_discrete_map",
    "settling_time",
    "task_pd_gains",
]

#: The settling band: 2 % of the initial error's norm (:data:`ppp_pin.settling.BAND`).
SETTLING_BAND = BAND
#: Relative tolerance on the settling time in :func:`compare` (plus two steps dt).
SETTLING_TOLERANCE = 0.05
#: Overshoot tolerance in :func:`compare` [percentage points].
OVERSHOOT_TOLERANCE = 2.0


#: The law's derivative has no closed form here (:class:`ppp_pin.control.linear.NoClosedForm`).
AnalyticalUnavailable = NoClosedForm


# --- the loop --------------------------------------------------------------------------------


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
            return state, self.states.reference(_task_vector(state.h_e, self.m), c)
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
            out.append(self.states.rate(_task_vector(state.h_e, self.m), c))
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


def _task_vector(force: np.ndarray, m: int) -> np.ndarray:
    """h_A of a 3-vector: itself (m = 3) or padded with zero moments (m = 6)."""
    return force if m == 3 else np.concatenate([force, np.zeros(m - 3)])


# --- Jacobians -------------------------------------------------------------------------------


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


def analytical_jacobian(loop: ClosedLoop, X: np.ndarray) -> np.ndarray:
    """A = ∂f/∂X at X in closed form: the plant by ``computeABADerivatives`` (with the URDF
    damping F_v and the contact stiffness), the law by its own ``torque_derivatives``
    (:mod:`ppp_pin.control.linear`), through the force h_e(q) (∂h_e/∂q = H = K n nᵀ J_P in
    contact) and, for a law with internal states c, through the reference they give:

    .. math:: \\frac{\\partial \\ddot q}{\\partial q}
              = \\frac{\\partial\\,\\mathrm{ABA}}{\\partial q}
              + B^{-1}\\Big(\\frac{\\partial \\tau_{law}}{\\partial q}
              - J_P^T K n n^T J_P - \\sum_k \\frac{\\partial J_P^T}{\\partial q_k} h_e\\Big),
              \\quad \\frac{\\partial \\ddot q}{\\partial \\dot q}
              = \\frac{\\partial\\,\\mathrm{ABA}}{\\partial \\dot q}
              + B^{-1}\\Big(\\frac{\\partial \\tau_{law}}{\\partial \\dot q} - F_v\\Big)

    Raises:
        AnalyticalUnavailable: the law has no closed form here (a pose task, a redundant law,
            q̇ ≠ 0 for task laws) or none at all (no ``torque_derivatives``: a law of one's own).
    """
    robot, nv, n = loop.robot, loop.robot.nv, loop.n
    q, dq, _ = loop.split(X)
    state, reference = loop.law_input(X)
    H = np.zeros((3, nv))
    contact = np.zeros((nv, nv))
    if state.in_contact:
        env = loop.environment
        H = env.stiffness * np.outer(env.n, env.n) @ state.J_P
        contact = state.J_P.T @ H + transpose_product(jacobian_derivatives(state), state.h_e)
    derivatives = getattr(loop.law, "torque_derivatives", None)
    if derivatives is None:
        raise AnalyticalUnavailable(f"{type(loop.law).__name__} has no torque_derivatives")
    law = derivatives(state, reference, *loop.estimate)
    T_q, T_c = law.q + law.h_e @ H, np.zeros((nv, loop.nc))
    A = np.zeros((n, n))
    if loop.states is not None:
        states = loop.states.derivatives()
        H_A = np.vstack([H, np.zeros((loop.m - 3, nv))])
        for T_r, r_c, r_h in zip(law.reference, states.reference_c, states.reference_h):
            if T_r is not None:
                T_c = T_c + T_r @ r_c
                T_q = T_q + T_r @ r_h @ H_A
        A[2 * nv :, :nv] = states.rate_h @ H_A
        A[2 * nv :, 2 * nv :] = states.rate_c
    damping = np.diag(np.asarray(robot.model.damping, float))
    tau_net = loop.torque(X) - damping @ dq - state.contact_torque
    ddq_dq, ddq_dv, Minv = pin.computeABADerivatives(robot.model, robot.data, q, dq, tau_net)
    Minv = np.triu(Minv) + np.triu(Minv, 1).T
    A[:nv, nv : 2 * nv] = np.eye(nv)
    A[nv : 2 * nv, :nv] = ddq_dq + Minv @ (T_q - contact)
    A[nv : 2 * nv, nv : 2 * nv] = ddq_dv + Minv @ (law.dq - damping)
    A[nv : 2 * nv, 2 * nv :] = Minv @ T_c
    return A


# --- equilibrium -----------------------------------------------------------------------------


def _theory(loop: ClosedLoop) -> tuple[np.ndarray, str, np.ndarray | None]:
    """The theory's equilibrium: the law's ``equilibrium(loop)`` (q* of a joint law; x_e* of a
    task law, q* by IK), its rule's text, x_e* (or None). A law without one: the set point,
    the guess the refinement starts from."""
    rule_of = getattr(loop.law, "equilibrium", None)
    if rule_of is None:
        target, rule = np.asarray(loop.set_point, float), "the set point (first guess)"
    else:
        target, rule = rule_of(loop)
    if loop.task is None:
        return target, rule, None
    return _task_ik(loop.robot, target, loop.task, loop.q_start), rule, target


def _task_ik(robot: Robot, x: np.ndarray, task: str, q: np.ndarray) -> np.ndarray:
    """q with the task pose x_e = x (position [m], ZYZ angles [rad]), by Gauss-Newton from q
    (the least-squares step: the nearest solution of a redundant arm). A revolute joint ends
    within π of where it started (its angle modulo 2π: the same pose); joint limits are not
    enforced otherwise: an equilibrium beyond them is reported, not hidden."""
    start = np.array(q, dtype=float)
    q = start.copy()
    for _ in range(100):
        state = RobotState(robot, q)
        error = state.task_error(x, task)
        if np.abs(error).max() < 1e-13:
            break
        q = q + np.linalg.lstsq(state.task_jacobian(task), error, rcond=None)[0]
    if robot.nq == robot.nv:
        revolute = np.asarray([unit == "rad" for unit in robot.joint_units])
        turns = np.round((q - start) / (2 * np.pi)) * revolute
        q = q - 2 * np.pi * turns
    return q


def _controller_equilibrium(loop: ClosedLoop, q: np.ndarray) -> np.ndarray:
    """c* for q*: the law's internal states at rest (z̃* = x_d − x_e*, ξ* = Uᵀ(x_e* [− x_d] −
    x_I0)), from its ``loop_states``; none for a law without."""
    if loop.states is None:
        return np.zeros(0)
    return loop.states.equilibrium(RobotState(loop.robot, q).task_pose(loop.task))


#: The largest Newton step of :func:`_refine` on any unknown [rad, m or the controller
#: state's units]: the refinement stays near the theory's first guess.
_NEWTON_STEP = 0.5


def _refine(loop: ClosedLoop, X: np.ndarray) -> tuple[np.ndarray, float]:
    """Newton on f(X) = 0 over (q, z̃, ξ) with q̇ = ż̃ = 0, each step at most
    ``_NEWTON_STEP`` and halved until the residual falls; returns X* and |f(X*)|_inf."""
    velocity = loop.rows("rest")
    velocity[loop.robot.nv : 2 * loop.robot.nv] = True
    unknown = ~velocity
    residual_rows = ~loop.position_rows

    def residual(u: np.ndarray) -> np.ndarray:
        Y = np.zeros(loop.n)
        Y[unknown] = u
        return loop.field(Y)[residual_rows]

    u = X[unknown].copy()
    r = residual(u)
    for _ in range(40):
        if np.abs(r).max() < 1e-11:
            break
        step = np.linalg.lstsq(numerical_jacobian(residual, u), -r, rcond=None)[0]
        step *= min(1.0, _NEWTON_STEP / max(np.abs(step).max(), 1e-300))
        for _ in range(30):  # backtracking: the residual must fall (no jump to a far branch)
            trial = residual(u + step)
            if np.abs(trial).max() < np.abs(r).max():
                break
            step *= 0.5
        else:
            break  # no descent: the refinement stops where it is (its residual is reported)
        u, r = u + step, trial
    Y = np.zeros(loop.n)
    Y[unknown] = u
    return Y, float(np.abs(r).max())


# --- sampled loop ----------------------------------------------------------------------------


def discrete_map(loop: ClosedLoop, A: np.ndarray, dt: float) -> np.ndarray:
    """Φ of the linear loop as simulated with step dt [s]: Φ = (I + dt S_P A)(I + dt S_V A)."""
    identity = np.eye(loop.n)
    S_V = np.diag(loop.velocity_rows.astype(float))
    S_P = np.diag(loop.position_rows.astype(float))
    return (identity + dt * S_P @ A) @ (identity + dt * S_V @ A)


def rk4_discrete_map(
    loop: ClosedLoop, A: np.ndarray, dt: float, gain: np.ndarray, q_star: np.ndarray
) -> np.ndarray:
    """Φ of the linear loop as simulated by classical RK4 with step dt [s].

    The simulator samples the law once per step and holds its τ over the step (zero-order
    hold: RK4's four stages all see the same τ_k = K X_k, ``gain`` K = ∂τ/∂X (nv, n)), so
    over a step the plant is ẋ_p = A_pp x_p + B_τ τ_k with τ_k constant, where
    B_τ = [0; B(q*)⁻¹] and A_pp is the plant block of A − B_τ K (the plant with τ frozen).
    on which one RK4 step is exactly

    .. math:: x_p^+ = R(dt A_{pp})\\,x_p + dt\\,P(dt A_{pp})\\,B_\\tau K X_k, \\qquad
              R(M) = \\sum_{k \\le 4} \\frac{M^k}{k!}, \\quad
              P(M) = \\sum_{k \\le 3} \\frac{M^k}{(k+1)!}

    (R, not e^{dt A}: it is what RK4 computes). The controller's own states (rows 2 nv on)
    are updated once per sample whatever the integrator: their rows are those of
    :func:`discrete_map`.
    """
    nv = loop.robot.nv
    identity = np.eye(2 * nv)
    B_tau = np.zeros((loop.n, nv))
    B_tau[nv : 2 * nv] = np.linalg.inv(RobotState(loop.robot, q_star).B)
    feedback = B_tau @ gain  # (n, n)
    M = dt * (A - feedback)[: 2 * nv, : 2 * nv]
    R, P, power = identity.copy(), identity.copy(), identity.copy()
    for k in range(1, 5):
        power = power @ M
        R += power / math.factorial(k)
        if k < 4:
            P += power / math.factorial(k + 1)
    Phi = discrete_map(loop, A, dt)
    Phi[: 2 * nv] = dt * P @ feedback[: 2 * nv]
    Phi[: 2 * nv, : 2 * nv] += R
    return Phi


def _spectral_radius(
    loop: ClosedLoop, A: np.ndarray, dt: float, step_map: Callable[..., np.ndarray] | None
) -> float:
    Phi = discrete_map(loop, A, dt) if step_map is None else step_map(dt)
    return float(np.abs(np.linalg.eigvals(Phi)).max())


def max_stable_dt(
    loop: ClosedLoop, A: np.ndarray, step_map: Callable[[float], np.ndarray] | None = None
) -> float | None:
    """The largest step dt [s] with ρ(Φ(dt)) < 1, by doubling from 10 µs then bisection
    (relative precision 1e-6); None if the continuous loop is not asymptotically stable.
    ``step_map`` (dt -> Φ(dt)): the integrator's map, default :func:`discrete_map` (Euler)."""
    if np.linalg.eigvals(A).real.max() >= -1e-9:
        return None
    low, high = 0.0, 1e-5
    while _spectral_radius(loop, A, high, step_map) < 1.0:
        low, high = high, 2.0 * high
        if high > 1e3:
            return math.inf
    while high - low > 1e-6 * high:
        middle = 0.5 * (low + high)
        if _spectral_radius(loop, A, middle, step_map) < 1.0:
            low = middle
        else:
            high = middle
    return low


# --- responses: the rule of overshoot (settling: ppp_pin.settling.settling_time) -----------


def overshoot(error: np.ndarray) -> float:
    """The overshoot [%]: the largest excursion of a component of e(t) beyond zero, opposite to
    its initial sign, over |e_i(0)|, among the components with |e_i(0)| ≥ 1 % of max |e_j(0)|."""
    error = np.asarray(error, float).reshape(len(error), -1)
    first = error[0]
    scale = np.abs(first).max()
    if scale == 0.0:
        return 0.0
    worst = 0.0
    for i in np.nonzero(np.abs(first) >= 0.01 * scale)[0]:
        beyond = -np.sign(first[i]) * error[:, i]
        worst = max(worst, float(beyond.max()) / abs(first[i]))
    return 100.0 * worst


# --- the analysis ----------------------------------------------------------------------------


@dataclass
class Analysis:
    """What :func:`analyze_loop` finds. :meth:`to_dict` gives the JSON of ``ppp-pin analyze``.

    Attributes:
        name: the experiment (or "loop").
        equilibrium: {"q", "x_e", "controller_state", "rule", "theory_q", "residual", ...}.
        A: the state matrix (n, n), state X − X* = (q − q*, q̇[, c − c*]) (analytical where
            available, else finite differences).
        B: input matrix (n, k) of δ set point (q_d, x_d or f_d) by central differences.
        C: output matrix (k', n), output q (joint laws) or x_e [m].
        eigenvalues: continuous-time eigenvalues [1/s].
        modes: one per real eigenvalue or complex pair: ω_n [rad/s], ζ, time constant [s].
        settling_time_2pct: predicted 2 % settling time [s] of the output, from the sampled
            linear loop's response from the run's start (None: not settled in the run).
        overshoot: predicted overshoot of the output [%], same response.
        discrete_eigenvalues: eigenvalues of Φ(dt); spectral_radius: their largest modulus.
        max_stable_dt: the largest dt [s] with ρ(Φ) < 1.
        jacobian_check: {"max_abs_difference", "relative_difference", "analytical"}.
        valid: whether the linear prediction should hold for the run; notes: why not
            (``reasons``, first) and what else to know.
        force_loop_margin: the outer force loop's margins (force laws; ∞ without a crossing),
            else None.
    """

    name: str
    loop: ClosedLoop
    equilibrium: dict[str, Any]
    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    eigenvalues: np.ndarray
    modes: list[dict[str, float]]
    settling_time_2pct: float | None
    overshoot: float
    discrete_eigenvalues: np.ndarray | None
    spectral_radius: float | None
    max_stable_dt: float | None
    jacobian_check: dict[str, Any]
    valid: bool
    notes: list[str]
    force_loop_margin: dict[str, float] | None = None
    reasons: list[str] = field(default_factory=list)
    predicted: dict[str, np.ndarray] = field(default_factory=dict, repr=False)

    def state_space(self) -> Any:
        """The loop as ``control.StateSpace(A, B, C, 0)``: input δ set point, output δy."""
        import control

        return control.ss(self.A, self.B, self.C, np.zeros((self.C.shape[0], self.B.shape[1])))

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready: the keys of issue 15, plus ``experiment``, ``state``, ``dt`` and
        ``force_loop_margin``; by :mod:`ppp_pin.jsonable` (NaN null, ±∞ "inf"/"-inf")."""
        return jsonable(
            {
                "experiment": self.name,
                "state": self.loop.state_names(),
                "dt": self.loop.dt,
                "equilibrium": jsonable(self.equilibrium),
                "A": self.A.tolist(),
                "eigenvalues": _complex_list(self.eigenvalues),
                "modes": self.modes,
                "settling_time_2pct": self.settling_time_2pct,
                "overshoot": self.overshoot,
                "discrete_eigenvalues": None
                if self.discrete_eigenvalues is None
                else _complex_list(self.discrete_eigenvalues),
                "spectral_radius": self.spectral_radius,
                "max_stable_dt": self.max_stable_dt,
                "jacobian_check": jsonable(self.jacobian_check),
                "valid": self.valid,
                "notes": list(self.notes),
                "force_loop_margin": self.force_loop_margin,
            }
        )

    def summary(self) -> str:
        """A few readable lines."""
        eq = self.equilibrium
        lines = [
            f"{self.name}: equilibrium ({eq['rule']})",
            f"  q* = {np.round(eq['q'], 6).tolist()}"
            + (
                f", x_e* = {np.round(eq['x_e'], 6).tolist()} m" if eq.get("x_e") is not None else ""
            ),
            "  modes:",
        ]
        for mode in self.modes:
            lines.append(
                f"    omega_n = {mode['omega_n']:.4g} rad/s, zeta = {mode['zeta']:.4g}, "
                f"time constant = {mode['time_constant']:.4g} s"
            )
        settle = self.settling_time_2pct
        lines.append(
            f"  predicted 2% settling time {_fmt(settle)} s, overshoot {self.overshoot:.3g} %"
        )
        if self.spectral_radius is not None:
            lines.append(
                f"  sampled at dt = {self.loop.dt:g} s: spectral radius {self.spectral_radius:.6f}"
                f", max stable dt = {_fmt(self.max_stable_dt)} s"
            )
        check = self.jacobian_check
        lines.append(
            "  Jacobian check (analytical vs finite differences): "
            + (
                f"relative difference {check['relative_difference']:.2e}"
                if check["analytical"]
                else check["reason"]
            )
        )
        if self.force_loop_margin:
            margin = self.force_loop_margin
            lines.append(
                f"  force loop: gain margin {_fmt(margin['gain_margin'])}, phase margin "
                f"{_fmt(margin['phase_margin_deg'])} deg"
            )
        lines.append(f"  valid: {self.valid}")
        lines += [f"  note: {note}" for note in self.notes]
        return "\n".join(lines)


def _fmt(value: float | None) -> str:
    return "none" if value is None or math.isnan(value) else f"{value:.4g}"


def _complex_list(values: np.ndarray) -> list[list[float]]:
    return [[float(v.real), float(v.imag)] for v in values]


def _modes(eigenvalues: np.ndarray) -> list[dict[str, float]]:
    """ω_n = |λ|, ζ = −Re λ/|λ|, time constant −1/Re λ, one per real λ or complex pair."""
    modes = []
    for value in sorted(eigenvalues, key=lambda v: (-v.real, abs(v.imag))):
        if value.imag < -1e-9 * max(1.0, abs(value)):
            continue
        magnitude = abs(value)
        modes.append(
            {
                "omega_n": float(magnitude),
                "zeta": float(-value.real / magnitude) if magnitude > 0 else 1.0,
                "time_constant": float(-1.0 / value.real) if value.real < 0 else math.inf,
            }
        )
    return modes


def _error_dynamics(law: Any) -> dict[str, Any] | None:
    """The tracking error's linear dynamics of a law with its own model as the plant (the
    law's ``error_dynamics()``: ë + K_d ė + K_p e = 0 for inverse dynamics, §7, §10;
    M_d ẍ̃ + K_D ẋ̃ + K_P x̃ = h_A, §12), as the equation and the eigenvalues of
    [[0, I], [−K_p, −K_d]]; None for a law without."""
    rule = getattr(law, "error_dynamics", None)
    if rule is None:
        return None
    Kp, Kd, equation = rule()
    size = Kp.shape[0]
    E = np.block([[np.zeros((size, size)), np.eye(size)], [-Kp, -Kd]])
    values = np.linalg.eigvals(E)
    values = values[np.lexsort((values.imag, values.real))]
    return {"equation": equation, "eigenvalues": _complex_list(values)}


def _input_matrix(loop: ClosedLoop, X_star: np.ndarray) -> np.ndarray:
    """∂f/∂(set point) at X* by central differences: q_d, x_d, or (force laws) f_d."""
    name = "set_point" if loop.f_d is None else "f_d"
    base = np.array(getattr(loop, name), dtype=float)

    def shifted(value: np.ndarray) -> np.ndarray:
        original = getattr(loop, name)
        setattr(loop, name, value)
        try:
            return loop.field(X_star)
        finally:
            setattr(loop, name, original)

    return numerical_jacobian(shifted, base)


def force_loop_margin(loop: ClosedLoop, X_star: np.ndarray) -> dict[str, float]:
    """Margins of the outer force loop L(s) = C_F(s) P(s) along the normal n (force laws);
    None for a margin that is infinite (no crossing).

    P: from x_F (an input added to the law's x_F, with its force feedback frozen) to
    f_e,n = K nᵀ J_P δq, the inner position loop closed; C_F = nᵀK_F n + nᵀK_I n / s.
    """
    import control

    nv, n = loop.robot.nv, _task_vector(loop.environment.n, loop.m)
    X, law = X_star.copy(), loop.law
    x_F_star = law.Kf @ (loop.f_d - _task_vector(loop.contact_force(X[:nv]), loop.m)) + (
        loop.x_I0 + loop.states.U @ X[2 * nv :]
    )

    def plant(Y: np.ndarray, u: float = 0.0) -> np.ndarray:
        q, dq = Y[:nv], Y[nv:]
        state = RobotState(loop.robot, q, dq, loop.contact_force(q))
        x_d = loop.set_point if law.parallel else None
        tau = law.torque(state, ForceReference(loop.f_d, x_F_star + u * n, x_d))
        return np.concatenate([dq, state.forward_dynamics(tau)])

    Y = X[: 2 * nv]
    A = numerical_jacobian(plant, Y)
    B = numerical_jacobian(lambda u: plant(Y, float(u[0])), np.zeros(1))
    J_P = RobotState(loop.robot, Y[:nv]).J_P
    C = np.hstack([loop.environment.stiffness * (loop.environment.n @ J_P), np.zeros(nv)])[None]
    P = control.ss(A, B, C, np.zeros((1, 1)))
    C_F = control.tf([float(n @ law.Kf @ n), float(n @ law.Ki @ n)], [1.0, 0.0])
    gm, pm, wcg, wcp = control.margin(control.series(C_F, P))

    def margin(value: float) -> float:  # no crossing: an infinite margin, no frequency (NaN)
        return math.inf if abs(value) >= 1e10 else float(value)

    return {
        "gain_margin": margin(gm),
        "phase_margin_deg": margin(pm),
        "phase_crossover_rad_s": margin(wcg),
        "gain_crossover_rad_s": margin(wcp),
    }


def analyze_loop(loop: ClosedLoop, name: str = "loop") -> Analysis:
    """Equilibrium, linearisation (analytical and finite differences), modes, the sampled
    loop and the validity of the linear prediction of ``loop`` (module docstring).

    numpy's floating-point warnings are silenced: an unstable loop's predicted response
    overflows to ∞ or NaN, and the analysis says so in words (``valid``, ``notes``)."""
    with np.errstate(all="ignore"):
        return _analyze_loop(loop, name)


def _analyze_loop(loop: ClosedLoop, name: str) -> Analysis:
    notes = list(loop.notes)
    q_theory, rule, x_theory = _theory(loop)
    X_theory = np.zeros(loop.n)
    X_theory[: loop.robot.nv] = q_theory
    X_theory[2 * loop.robot.nv :] = _controller_equilibrium(loop, q_theory)
    X_star, residual = _refine(loop, X_theory)
    nv = loop.robot.nv
    q_star = X_star[:nv]
    x_star = None if loop.task is None else loop.output(X_star)
    equilibrium = {
        "rule": rule,
        "q": q_star,
        "x_e": x_star,
        "controller_state": X_star[2 * nv :],
        "theory_q": q_theory,
        "theory_x_e": x_theory,
        "theory_gap": float(np.abs(q_star - q_theory).max()),
        "residual": residual,
        "torque": loop.torque(X_star),
        "force": loop.contact_force(q_star),
    }
    error_dynamics = _error_dynamics(loop.law)
    if error_dynamics is not None:
        equilibrium["error_dynamics"] = error_dynamics
    if residual > 1e-6:
        notes.append(f"no equilibrium found near the theory's (residual {residual:.3g})")
    A_fd = numerical_jacobian(loop.field, X_star)
    try:
        A_an = analytical_jacobian(loop, X_star)
        difference = float(np.abs(A_an - A_fd).max())
        check: dict[str, Any] = {
            "analytical": True,
            "max_abs_difference": difference,
            "relative_difference": difference / max(1.0, float(np.abs(A_an).max())),
        }
        A = A_an
    except AnalyticalUnavailable as exc:
        check = {"analytical": False, "reason": f"finite differences only: {exc}"}
        A = A_fd
    eigenvalues = np.linalg.eigvals(A)
    eigenvalues = eigenvalues[np.lexsort((eigenvalues.imag, eigenvalues.real))]
    reasons: list[str] = []  # why the linear prediction does not hold for the run
    if np.any(np.asarray(loop.robot.model.friction) != 0.0):
        reasons.append("Coulomb friction F_s sign(dq) has no linearisation at dq = 0")
    if loop.time_varying:
        reasons.append(loop.time_varying)
    if loop.theta_hat is not None:
        reasons.append(
            "adaptive law: theta_hat is frozen at the true theta (the ideal-adaptation loop); "
            "in the run it moves, so the prediction is indicative only"
        )
    if eigenvalues.real.max() >= -1e-9:
        reasons.append("the linearised loop is not asymptotically stable")
    T_tau = numerical_jacobian(loop.torque, X_star)
    step_map = None  # dt -> Φ(dt) of the run's integrator (None: Euler's discrete_map)
    if loop.integrator == "rk4":
        def step_map(dt: float) -> np.ndarray:
            return rk4_discrete_map(loop, A, dt, T_tau, q_star)
    Phi = discrete_map(loop, A, loop.dt) if step_map is None else step_map(loop.dt)
    discrete = np.linalg.eigvals(Phi)
    discrete = discrete[np.argsort(-np.abs(discrete))]
    radius = float(np.abs(discrete).max())
    max_dt = max_stable_dt(loop, A, step_map)
    if radius >= 1.0:
        stable = "" if max_dt is None else f"; max stable dt {max_dt:.4g} s"
        reasons.append(
            f"the sampled loop is unstable at dt = {loop.dt:g} s (spectral radius "
            f"{radius:.4g} >= 1{stable})"
        )
    # The sampled linear response from the run's start, the run's rule applied to it.
    X0 = loop.start()
    steps = round(loop.duration / loop.dt)
    C = numerical_jacobian(loop.output, X_star)
    B = _input_matrix(loop, X_star)
    delta = np.empty((steps + 1, loop.n))
    delta[0] = X0 - X_star
    for k in range(steps):
        delta[k + 1] = Phi @ delta[k]
    t = np.arange(steps + 1) * loop.dt
    finite = np.isfinite(delta).all(axis=1)
    if not finite.all():
        reasons.append(
            f"the sampled linear response overflows from t = {t[np.argmin(finite)]:.3f} s "
            "(the loop is unstable as sampled)"
        )
    error = delta @ C.T
    settle = settling_time(t, error)
    over = overshoot(error)
    if settle is None:
        notes.append(
            f"the linear response is not within 2 % by the end of the run ({loop.duration} s)"
        )
    tau = equilibrium["torque"] + delta @ T_tau.T
    over_limit = np.abs(tau) > loop.torque_limit
    if over_limit.any():
        joints = [loop.robot.joint_names[j] for j in np.nonzero(over_limit.any(axis=0))[0]]
        first = float(t[np.nonzero(over_limit.any(axis=1))[0][0]])
        reasons.append(
            f"torque saturation: the linear loop asks more than the limit on {joints} "
            f"from t = {first:.3f} s"
        )
    q_path = delta[:, :nv] + q_star
    outside = (q_path < loop.robot.q_lower - 1e-9) | (q_path > loop.robot.q_upper + 1e-9)
    if outside.any():
        joints = [loop.robot.joint_names[j] for j in np.nonzero(outside.any(axis=0))[0]]
        if loop.joint_limits == "record":
            notes.append(f"joint limits: {joints} leave their range (recorded, not stopped)")
        else:
            reasons.append(
                f"joint limits: {joints} leave their range (joint_limits={loop.joint_limits!r})"
            )
    if loop.environment is not None:
        env = loop.environment
        x_path = np.array(  # the finite part of the response (an unstable one overflows)
            [
                RobotState(loop.robot, q).position
                for q in q_path[finite][:: max(1, steps // 200)]
            ]
        )
        depth = (x_path - np.asarray(env.rest_position)) @ env.n
        inside = depth > 0.0
        if inside.any() != inside.all():
            reasons.append("contact switching: the response crosses the contact plane")
        elif inside.all():
            notes.append("in contact throughout: the linear model includes the plane's stiffness K")
    margin = None if loop.f_d is None else force_loop_margin(loop, X_star)
    if loop.frequency is not None:
        omega = loop.frequency
        H = C @ np.linalg.solve(1j * omega * np.eye(loop.n) - A, B)
        equilibrium["frequency_response"] = {
            "omega": omega,
            "gain": np.abs(np.diag(H)),
            "phase_rad": np.angle(np.diag(H)),
            "what": "H(jw) = C (jw I - A)^-1 B from q_d to q, per joint: the steady response "
            "to q_d = A sin(wt) is |H| A sin(wt + arg H)",
        }
    return Analysis(
        name=name,
        loop=loop,
        equilibrium=equilibrium,
        A=A,
        B=B,
        C=C,
        eigenvalues=eigenvalues,
        modes=_modes(eigenvalues),
        settling_time_2pct=settle,
        overshoot=over,
        discrete_eigenvalues=discrete,
        spectral_radius=radius,
        max_stable_dt=max_dt,
        jacobian_check=check,
        valid=not reasons,
        notes=reasons + notes,
        reasons=reasons,
        force_loop_margin=margin,
        predicted={"t": t, "error": error, "state": delta, "torque": tau},
    )


# --- experiments -----------------------------------------------------------------------------


def experiment_loop(
    name: str,
    robot: Any = None,
    ee: str | None = None,
    derive: bool | None = None,
    **overrides: Any,
) -> ClosedLoop:
    """The :class:`ClosedLoop` of experiment ``name`` (its configuration with ``overrides``),
    built from the configuration's fields as the experiment's runner builds its law
    (``config.law(robot)``).

    ``robot``, ``ee`` and ``derive`` as :func:`ppp_pin.experiments.config`: a built-in name, a
    URDF or robot-card path or a loaded :class:`~ppp_pin.robot.Robot`; on any robot but the
    experiment's own the loop is that robot's under the set-up derived for it
    (:mod:`ppp_pin.experiments.derived`).

    Raises:
        ExperimentError: an unknown name or override, or a family that does not fit the robot
            (the message says why and which robots do).
        InvalidArgumentError: an experiment the analysis does not cover.
    """
    from ppp_pin import experiments

    config = experiments.config(name, robot, ee, derive, **overrides)
    label = getattr(name, "name", name)
    return config_loop(config, robot if isinstance(robot, Robot) else None, label)


def config_loop(config: Any, robot: Robot | None = None, name: str = "") -> ClosedLoop:
    """The :class:`ClosedLoop` of an experiment's configuration ``config`` (e.g. the
    ``config`` of an :class:`~ppp_pin.experiments.ExperimentResult`: the loop of the very
    run), on ``robot`` for a set-up derived for it (None: the robot the configuration names).

    Raises:
        InvalidArgumentError: a configuration the analysis does not cover.
    """
    from ppp_pin.experiments._base import is_derived

    if not getattr(config, "analysed", False):
        raise InvalidArgumentError(
            f"no analysis for experiment {name!r} ({type(config).__name__}); analysed: "
            f"{', '.join(analysable())}"
        )
    loop = config.loop(robot if is_derived(config) else None)
    loop.dt, loop.duration = config.dt, config.duration
    loop.integrator, loop.joint_limits = config.integrator, config.joint_limits
    from ppp_pin.sim import torque_limits

    loop.torque_limit = torque_limits(loop.robot, config.simulation_settings())
    return loop


def analysable() -> tuple[str, ...]:
    """The experiments of the catalogue :func:`analyze` covers."""
    from ppp_pin import experiments

    return tuple(name for name in experiments.names() if covers(experiments.get(name).config()))


def covers(config: Any) -> bool:
    """Whether :func:`config_loop` has a loop for ``config`` (an experiment's configuration,
    e.g. ``result.config``: its ``analysed``), without building any other."""
    return bool(getattr(config, "analysed", False))


def analyze(
    name: str,
    robot: Any = None,
    ee: str | None = None,
    derive: bool | None = None,
    **overrides: Any,
) -> Analysis:
    """:func:`analyze_loop` of experiment ``name`` with its configuration's ``overrides``, on
    ``robot`` (:func:`experiment_loop`: the PPP's report set-up by default, on another robot
    the set-up derived for it, as :func:`ppp_pin.experiments.run` runs it; ``name`` may be
    an :class:`~ppp_pin.Experiment` of your own)."""
    label = getattr(name, "name", name)
    return analyze_loop(experiment_loop(name, robot, ee, derive, **overrides), label)


# --- predicted vs measured -------------------------------------------------------------------


class Comparison(NamedTuple):
    """Predicted vs measured settling time [s], overshoot [%] and equilibrium, with a verdict."""

    predicted_settling_time: float | None
    measured_settling_time: float | None
    predicted_overshoot: float
    measured_overshoot: float
    equilibrium: np.ndarray
    final: np.ndarray
    equilibrium_gap: float
    verdict: str
    agrees: bool

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready (arrays as lists, NaN null, ±∞ "inf"/"-inf": :mod:`ppp_pin.jsonable`)."""
        return jsonable(self._asdict())

    def summary(self) -> str:
        """One line: predicted vs measured settling and overshoot, the final gap, the verdict."""
        return (
            f"settling (2 %): predicted {_fmt(self.predicted_settling_time)} s, measured "
            f"{_fmt(self.measured_settling_time)} s; overshoot: predicted "
            f"{self.predicted_overshoot:.3g} %, measured {self.measured_overshoot:.3g} %; "
            f"final vs equilibrium {self.equilibrium_gap:.3g}; verdict: {self.verdict}"
        )


def compare(analysis: Analysis, result: Any) -> Comparison:
    """The analysis beside a run of the same experiment (an ExperimentResult or
    SimulationResult): the measured output error e(t) = y(t) − y* (y = q or x_e) by the rules of
    :func:`settling_time` and :func:`overshoot`, the final y vs y*.

    Verdict ``"agrees"`` when the settling times differ by at most 5 % of the prediction plus
    two steps, the overshoots by at most 2 percentage points and the final output lies within
    2 % of the initial error of y*; ``"not comparable"`` when the analysis is not ``valid``
    (the reasons are its notes); else ``"disagrees"``.
    """
    sim = getattr(result, "sim", result)
    loop = analysis.loop
    y_star = analysis.loop.output(
        np.concatenate([analysis.equilibrium["q"], np.zeros(loop.n - loop.robot.nv)])
    )
    y = sim.q if loop.task is None else sim.x
    error = y - y_star
    measured = settling_time(sim.t, error)
    measured_over = overshoot(error)
    gap = float(np.linalg.norm(error[-1]))
    scale = float(np.linalg.norm(error[0])) or 1.0
    predicted = analysis.settling_time_2pct
    settle_ok = (predicted is None and measured is None) or (
        predicted is not None
        and measured is not None
        and abs(measured - predicted) <= SETTLING_TOLERANCE * predicted + 2 * sim.settings.dt
    )
    over_ok = abs(measured_over - analysis.overshoot) <= OVERSHOOT_TOLERANCE
    final_ok = gap <= SETTLING_BAND * scale
    agrees = bool(settle_ok and over_ok and final_ok)
    if not analysis.valid:
        verdict = "not comparable (" + "; ".join(analysis.reasons) + ")"
    else:
        verdict = "agrees" if agrees else "disagrees"
    return Comparison(
        predicted, measured, analysis.overshoot, measured_over, y_star, y[-1], gap, verdict, agrees
    )


# --- gain design -----------------------------------------------------------------------------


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
