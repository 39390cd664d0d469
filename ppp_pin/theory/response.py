"""Closed-loop analysis: the linear theory of a loop beside its simulation (issue 15).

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

By experiment name, on any robot (``analyze(name, robot=R)``): :mod:`ppp_pin.analysis`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ppp_pin.jsonable import jsonable
from ppp_pin.settling import settling_time
from ppp_pin.state import RobotState
from ppp_pin.theory.linearize import (
    AnalyticalUnavailable,
    analytical_jacobian,
    controller_equilibrium,
    discrete_map,
    force_loop_margin,
    input_matrix,
    max_stable_dt,
    predicted_equilibrium,
    refine_equilibrium,
    rk4_discrete_map,
)
from ppp_pin.theory.loop import ClosedLoop, numerical_jacobian

__all__ = ["Analysis", "analyze_loop", "number_text", "overshoot"]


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
            f"  predicted 2% settling time {number_text(settle)} s, "
            f"overshoot {self.overshoot:.3g} %"
        )
        if self.spectral_radius is not None:
            lines.append(
                f"  sampled at dt = {self.loop.dt:g} s: spectral radius {self.spectral_radius:.6f}"
                f", max stable dt = {number_text(self.max_stable_dt)} s"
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
                f"  force loop: gain margin {number_text(margin['gain_margin'])}, phase margin "
                f"{number_text(margin['phase_margin_deg'])} deg"
            )
        lines.append(f"  valid: {self.valid}")
        lines += [f"  note: {note}" for note in self.notes]
        return "\n".join(lines)


def number_text(value: float | None) -> str:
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


def analyze_loop(loop: ClosedLoop, name: str = "loop") -> Analysis:
    """Equilibrium, linearisation (analytical and finite differences), modes, the sampled
    loop and the validity of the linear prediction of ``loop`` (module docstring).

    numpy's floating-point warnings are silenced: an unstable loop's predicted response
    overflows to ∞ or NaN, and the analysis says so in words (``valid``, ``notes``)."""
    with np.errstate(all="ignore"):
        return _analyze_loop(loop, name)


def _analyze_loop(loop: ClosedLoop, name: str) -> Analysis:
    notes = list(loop.notes)
    q_theory, rule, x_theory = predicted_equilibrium(loop)
    X_theory = np.zeros(loop.n)
    X_theory[: loop.robot.nv] = q_theory
    X_theory[2 * loop.robot.nv :] = controller_equilibrium(loop, q_theory)
    X_star, residual = refine_equilibrium(loop, X_theory)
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
    B = input_matrix(loop, X_star)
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

