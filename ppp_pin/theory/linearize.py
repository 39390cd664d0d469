"""The closed loop linearised: its Jacobian A = ∂f/∂X (analytically and by finite differences),
the equilibrium it is taken at (the law's rule, refined by Newton), the sampled loop's map
Φ(dt) and the largest stable step, the input matrix and the force loop's margins.

Equations in :mod:`ppp_pin.theory.response` (items 1, 2, 4, 5).
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
import pinocchio as pin

from ppp_pin.control.linear import NoClosedForm, jacobian_derivatives, transpose_product
from ppp_pin.control.references import ForceReference
from ppp_pin.robot import Robot
from ppp_pin.state import RobotState
from ppp_pin.theory.loop import ClosedLoop, numerical_jacobian, task_vector

__all__ = [
    "AnalyticalUnavailable",
    "analytical_jacobian",
    "controller_equilibrium",
    "discrete_map",
    "force_loop_margin",
    "input_matrix",
    "max_stable_dt",
    "predicted_equilibrium",
    "refine_equilibrium",
    "rk4_discrete_map",
]

#: The law's derivative has no closed form here (:class:`ppp_pin.control.linear.NoClosedForm`).
AnalyticalUnavailable = NoClosedForm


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


def predicted_equilibrium(loop: ClosedLoop) -> tuple[np.ndarray, str, np.ndarray | None]:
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


def controller_equilibrium(loop: ClosedLoop, q: np.ndarray) -> np.ndarray:
    """c* for q*: the law's internal states at rest (z̃* = x_d − x_e*, ξ* = Uᵀ(x_e* [− x_d] −
    x_I0)), from its ``loop_states``; none for a law without."""
    if loop.states is None:
        return np.zeros(0)
    return loop.states.equilibrium(RobotState(loop.robot, q).task_pose(loop.task))


#: The largest Newton step of :func:`refine_equilibrium` on any unknown [rad, m or the controller
#: state's units]: the refinement stays near the theory's first guess.
NEWTON_STEP = 0.5


def refine_equilibrium(loop: ClosedLoop, X: np.ndarray) -> tuple[np.ndarray, float]:
    """Newton on f(X) = 0 over (q, z̃, ξ) with q̇ = ż̃ = 0, each step at most
    ``NEWTON_STEP`` and halved until the residual falls; returns X* and |f(X*)|_inf."""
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
        step *= min(1.0, NEWTON_STEP / max(np.abs(step).max(), 1e-300))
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



def input_matrix(loop: ClosedLoop, X_star: np.ndarray) -> np.ndarray:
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

    nv, n = loop.robot.nv, task_vector(loop.environment.n, loop.m)
    X, law = X_star.copy(), loop.law
    x_F_star = law.Kf @ (loop.f_d - task_vector(loop.contact_force(X[:nv]), loop.m)) + (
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

