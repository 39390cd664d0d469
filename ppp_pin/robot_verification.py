"""The verification table of ``ppp-pin report --robot R`` for a robot other than the PPP.

The PPP's report compares printed numbers (:mod:`ppp_pin.verification`); another robot has no
printed numbers, so every model quantity is computed by at least two independent derivations
and compared, and every experiment's steady state is compared with the theory computed from
its recorded gains. Each comparison is a :class:`~ppp_pin.verification.Check` (``printed`` is
the reference derivation, ``computed`` ppp-pin's), status ``"pass"`` or ``"fail"``, or
``"skipped"`` for sympy checks whose derivation ran out of its time budget (a visible row,
counted neither as a pass nor as a failure).

Model quantities, at ``STATES`` = 5 seeded configurations inside the joint box:

- B(q): CRBA against the columns of RNEA (B e_i = RNEA(q, 0, e_i) − g(q)), and against the
  sympy Lagrangian (:func:`ppp_pin.symbolic.derive_chain`, up to 4 joints,
  within the symbolic time budget of the model sections);
- g(q): RNEA(q, 0, 0) against the finite-difference gradient of the potential energy, and
  against sympy's ∂U/∂q;
- C(q, q̇): Pinocchio's Coriolis matrix against RNEA (C q̇ = RNEA(q, q̇, 0) − g without the
  damping), Ḃ − 2C skew-symmetric with Ḃ by central differences, and sympy's Christoffel C;
- J_P(q): Pinocchio's frame Jacobian against central differences of the forward kinematics,
  and against sympy's ∂p_E/∂q;
- B_A, g_A of the position task (square J_P only): the general formulas
  (:func:`ppp_pin.dynamics.operational_space`) against sympy.

Experiments (:func:`experiment_checks`): the final state of each run against its theory
(PD + g reaches q_d; without g K_p (q_d − q*) = g(q*); inverse dynamics tracks; the mismatched
model's error e = (B̂ K_p)⁻¹ (g − ĝ); the adaptive error shrinks; operational PD reaches x_d, or
K_P (x_d − x*) = g_A(q*) without g; the contact balances of sections 11-13; f_e = f_d of
sections 14-15) and, for every run, the equations of motion in the log at four rows:
B(q_k) q̈_k + n(q_k, q̇_k) = τ_k − J_P(q_k)ᵀ h_e,k (q̈_k from the semi-implicit Euler log).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import Any

import numpy as np
import pinocchio as pin

from ppp_pin import settling
from ppp_pin.robot import Robot
from ppp_pin.verification import Check, make_check

__all__ = ["experiment_checks", "model_checks"]

STATES = 5
_SEED = 20240601


def _B(robot: Robot, data: pin.Data, q: np.ndarray) -> np.ndarray:
    B = pin.crba(robot.model, data, q)
    return np.triu(B) + np.triu(B, 1).T


def _potential(robot: Robot, data: pin.Data, q: np.ndarray) -> float:
    return float(pin.computePotentialEnergy(robot.model, data, q))


def _position(robot: Robot, data: pin.Data, q: np.ndarray) -> np.ndarray:
    pin.framesForwardKinematics(robot.model, data, q)
    return data.oMf[robot.ee_frame_id].translation.copy()


def _J_P(robot: Robot, data: pin.Data, q: np.ndarray) -> np.ndarray:
    pin.computeJointJacobians(robot.model, data, q)
    pin.updateFramePlacements(robot.model, data)
    J = pin.getFrameJacobian(robot.model, data, robot.ee_frame_id, pin.LOCAL_WORLD_ALIGNED)
    return np.asarray(J)[:3].reshape(3, robot.nv)


def _states(robot: Robot) -> list[tuple[np.ndarray, np.ndarray]]:
    rng = np.random.default_rng(_SEED)
    lower = np.maximum(robot.q_lower, -np.pi)
    upper = np.minimum(robot.q_upper, np.pi)
    return [
        (rng.uniform(lower, upper), rng.normal(size=robot.nv)) for _ in range(STATES)
    ]


def _worst(pairs: list[tuple[np.ndarray, np.ndarray]]) -> tuple[float, float]:
    """Largest |a − b| over the pairs and the largest |a| (for a relative tolerance)."""
    deviation = max(float(np.max(np.abs(np.asarray(a) - np.asarray(b)))) for a, b in pairs)
    scale = max(float(np.max(np.abs(np.asarray(a)))) for a, _ in pairs)
    return deviation, max(scale, 1.0)


def _check(id: str, section: str, quantity: str, reference: str, pairs: list, how: str) -> Check:
    deviation, scale = _worst(pairs)
    return make_check(
        id, section, quantity, reference, np.asarray(pairs[0][1]), deviation, 1e-6 * scale, how
    )


def _skipped(
    id: str, section: str, quantity: str, budget: float, stage: str, reason: str
) -> Check:
    """A row for the sympy checks of a stage not derived: status ``"skipped"``."""
    from ppp_pin import symbolic

    text = (f"skipped (symbolic budget of {budget:g} s ran out: "
            f"{symbolic.STAGE_TITLES[stage]} not derived in time)"
            if reason.startswith("skipped")
            else f"skipped (the symbolic derivation {reason})")  # fmt: skip
    return Check(id, section, quantity, "sympy", "not derived", float("nan"), 0.0, "skipped",
                 text)  # fmt: skip


def model_checks(
    robot: Robot, chain: Any = None, budget: float | None = None, *, derived: bool = False
) -> list[Check]:
    """Every model quantity from two (or three) independent derivations (module docstring).

    Args:
        robot: the robot.
        chain: the :class:`~ppp_pin.symbolic.ChainModel` the model sections were derived
            from (:func:`ppp_pin.modelinfo.model_sections`' ``chain_sink``), reused here; with
            ``derived`` False it is derived now within ``budget``.
        budget: the symbolic time budget [s] the chain was (or is) derived within
            (default :data:`ppp_pin.modelinfo.DEFAULT_SYMBOLIC_BUDGET`).
        derived: ``chain`` is the model sections' (None: not even its kinematics in time).

    The sympy checks of a stage the derivation did not reach within the budget are one row
    each with status ``"skipped"`` that names the budget and the stage: neither a pass nor
    a failure (:func:`ppp_pin.verification.summarize` counts them apart).
    """
    from ppp_pin import dynamics, symbolic

    data = robot.model.createData()
    states = _states(robot)
    zero = np.zeros(robot.nv)
    eye = np.eye(robot.nv)
    h = 1e-6

    def rnea(q: np.ndarray, v: np.ndarray, a: np.ndarray) -> np.ndarray:
        return np.asarray(pin.rnea(robot.model, data, q, v, a)).copy()

    def gravity(q: np.ndarray) -> np.ndarray:
        return rnea(q, zero, zero)

    def coriolis(q: np.ndarray, v: np.ndarray) -> np.ndarray:
        return np.asarray(pin.computeCoriolisMatrix(robot.model, data, q, v)).copy()

    def fd(f: Callable[[np.ndarray], Any], q: np.ndarray) -> np.ndarray:
        return np.column_stack(
            [(np.asarray(f(q + h * e)) - np.asarray(f(q - h * e))) / (2 * h) for e in eye]
        )

    checks = [
        _check(
            "2/B-rnea", "2", "B(q), CRBA", "RNEA columns B e_i = RNEA(q, 0, e_i) - g",
            [(np.column_stack([rnea(q, zero, e) - gravity(q) for e in eye]), _B(robot, data, q))
             for q, _ in states],
            "Pinocchio's CRBA against its RNEA with unit accelerations",
        ),
        _check(
            "3.2/g-fd", "3.2", "g(q), RNEA(q, 0, 0)", "finite differences of U(q)",
            [(fd(lambda x: [_potential(robot, data, x)], q).ravel(), gravity(q))
             for q, _ in states],
            "g = dU/dq by central differences (h = 1e-6) of Pinocchio's potential energy",
        ),
        _check(
            "3.1/C-rnea", "3.1", "C(q, dq) dq", "RNEA(q, dq, 0) - g(q)",
            [(rnea(q, v, zero) - gravity(q), coriolis(q, v) @ v) for q, v in states],
            "Pinocchio's Coriolis matrix (Christoffel form) against its RNEA",
        ),
        _check(
            "3.1/skew", "3.1", "dB/dt - 2C + (dB/dt - 2C)^T", "zero (skew-symmetry)",
            [(np.zeros((robot.nv, robot.nv)),
              (lambda N: N + N.T)(
                  (_B(robot, data, q + h * v) - _B(robot, data, q - h * v)) / (2 * h)
                  - 2 * coriolis(q, v)))
             for q, v in states],
            "dB/dt by central differences along dq",
        ),
        _check(
            "4/J_P-fd", "4", "J_P(q), Pinocchio", "finite differences of p_E(q)",
            [(fd(lambda x: _position(robot, data, x), q), _J_P(robot, data, q))
             for q, _ in states],
            "central differences (h = 1e-6) of the forward kinematics",
        ),
    ]  # fmt: skip
    reason = symbolic.symbolic_skip_reason(robot.model)
    if reason is not None:
        return checks
    from ppp_pin.modelinfo import DEFAULT_SYMBOLIC_BUDGET

    budget = DEFAULT_SYMBOLIC_BUDGET if budget is None else budget
    if not derived:
        chain = symbolic.derive_chain(robot, {}, budget=budget)
    skipped = dict(chain.skipped) if chain is not None else dict.fromkeys(
        symbolic.CHAIN_STAGES, "skipped: beyond the budget")  # fmt: skip
    if chain is None or chain.C is None:  # not derived within the budget
        stage = next(s for s in ("kinematics", "inertia", "coriolis") if s in skipped)
        return [*checks, _skipped("2/B,g,C-sympy", "2", "B, g, C and J_P against sympy",
                                  budget, stage, skipped[stage])]  # fmt: skip
    symbols = (*chain.q, *chain.dq)

    def numeric(expr: Any) -> Callable[[np.ndarray, np.ndarray], np.ndarray]:
        import sympy as sp

        f = sp.lambdify(symbols, expr, "numpy")
        return lambda q, v: np.asarray(f(*q, *v), dtype=float)

    B_sym, g_sym, C_sym = numeric(chain.B), numeric(chain.g), numeric(chain.C)
    J_sym = numeric(chain.J_A)
    checks += [
        _check(
            "2/B-sympy", "2", "B(q), CRBA", "sympy Lagrangian (derive_chain)",
            [(B_sym(q, v), _B(robot, data, q)) for q, v in states],
            "sum of m J_P^T J_P + J_O^T R I R^T J_O from the URDF's inertias, in sympy",
        ),
        _check(
            "3.2/g-sympy", "3.2", "g(q), RNEA(q, 0, 0)", "sympy dU/dq",
            [(g_sym(q, v).ravel(), gravity(q)) for q, v in states],
            "the symbolic potential energy's gradient",
        ),
        _check(
            "3.1/C-sympy", "3.1", "C(q, dq), Pinocchio", "sympy Christoffel symbols",
            [(C_sym(q, v), coriolis(q, v)) for q, v in states],
            "C from the Christoffel symbols of the symbolic B",
        ),
        _check(
            "4/J_P-sympy", "4", "J_P(q), Pinocchio", "sympy dp_E/dq",
            [(J_sym(q, v).reshape(3, robot.nv), _J_P(robot, data, q)) for q, v in states],
            "the symbolic forward kinematics differentiated",
        ),
    ]  # fmt: skip
    if "operational" in skipped:
        checks.append(_skipped("5/B_A,g_A-sympy", "5.1", "B_A and g_A against sympy", budget,
                               "operational", skipped["operational"]))  # fmt: skip
    if chain.B_A is not None:
        BA_sym, gA_sym = numeric(chain.B_A), numeric(chain.g_A)
        square = [
            (q, v) for q, v in states
            if np.linalg.svd(_J_P(robot, data, q), compute_uv=False)[-1] > 1e-2
        ]  # fmt: skip
        if square:
            checks += [
                _check(
                    "5/B_A-sympy", "5.1", "B_A(q), general formula", "sympy J^-T B J^-1",
                    [(BA_sym(q, v), dynamics.operational_space(robot, q, zero).B_A)
                     for q, v in square],
                    "B_A = (J B^-1 J^T)^-1 against the symbolic J^-T B J^-1",
                ),
                _check(
                    "5/g_A-sympy", "5.1", "g_A(q), general formula", "sympy J^-T g",
                    [(gA_sym(q, v).ravel(), dynamics.operational_space(robot, q, zero).g_A)
                     for q, v in square],
                    "g_A = B_A J B^-1 g against the symbolic J^-T g",
                ),
            ]  # fmt: skip
    return checks


# --- the experiments ---------------------------------------------------------------------------


def _robot(result: Any) -> Robot:
    from ppp_pin.robot import load_robot

    robot = load_robot(**result.robot_load)
    gravity = (result.setup or {}).get("gravity")
    if gravity is not None:
        robot.model.gravity = pin.Motion(np.asarray(gravity, dtype=float), np.zeros(3))
    return robot


def _steady(sim: Any) -> slice:
    """The rows a steady value is averaged over (:func:`ppp_pin.settling.steady_window`)."""
    return settling.steady_window(len(sim.t), sim.settings.dt)


def _final(result: Any, robot: Robot) -> list[Check]:
    """The steady state of the run against its theory (module docstring)."""
    name, sim, config = result.name, result.sim, result.config
    data = robot.model.createData()
    gains = {k: np.asarray(result.controller[k], dtype=float) for k in ("Kp",)
             if k in result.controller}  # fmt: skip
    steady = _steady(sim)
    q_rest = sim.q[steady].mean(axis=0)
    quantity, reference, deviation, tolerance, how = "", "", np.nan, 0.0, ""
    if name == "joint_pd_gravity":
        quantity, reference = "final q", "q_d"
        deviation, tolerance = np.abs(q_rest - np.asarray(config.q_d)).max(), 1e-5
        how = "tau = g + Kp (q_d - q) - Kd dq rests at q = q_d"
    elif name == "joint_pd_no_gravity":
        g = pin.computeGeneralizedGravity(robot.model, data, q_rest)
        quantity, reference = "Kp (q_d - q*) - g(q*)", "0"
        deviation = np.abs(gains["Kp"] @ (np.asarray(config.q_d) - q_rest) - g).max()
        tolerance = 1e-3 * max(1.0, np.abs(g).max())
        how = "without compensation the PD rests where Kp (q_d - q*) = g(q*) (recorded Kp)"
    elif name in ("joint_inverse_dynamics", "joint_pd_sine") or name.startswith("adaptive"):
        error = np.abs(sim.signals["q_d"] - sim.q)
        last = settling.tracking_tail(sim.t)
        if name == "joint_inverse_dynamics":
            quantity, reference = "largest tracking error", "0 (sampling only)"
            deviation, tolerance = error.max(), 1e-3
            how = "e'' + Kd e' + Kp e = 0 with the true model"
        else:
            quantity, reference = "error over the last 2 s / largest error", "< 1 (it settles)"
            ratio = error[last].max(axis=0) / np.maximum(error.max(axis=0), 1e-12)
            deviation = float(np.max(ratio))
            tolerance = 0.95
            how = ("the transient decays: a PD with lag (sinusoid) or Slotine-Li sigma -> 0"
                   " (adaptive)")
    elif name == "joint_inverse_dynamics_mismatch":
        scale = float(result.model_mismatch["mass_scale"])
        q_d = np.asarray(sim.signals["q_d"][-1])
        B = _B(robot, data, sim.q[-1])
        g = pin.computeGeneralizedGravity(robot.model, data, sim.q[-1])
        expected = np.linalg.solve(scale * B @ gains["Kp"], g - scale * g)
        quantity, reference = "final error q_d - q", "(B_hat Kp)^-1 (g - g_hat)"
        deviation, tolerance = np.abs(expected - (q_d - sim.q[-1])).max(), 1e-5
        how = "at rest B_hat Kp e + g_hat = g with the law's scaled masses"
    elif name.startswith("operational_pd") and len(config.x_d) == 6:
        return [_pose_pd(result, robot, q_rest)]
    elif name.startswith("operational_pd"):
        x_d, x_rest = np.asarray(config.x_d), sim.x[steady].mean(axis=0)
        if config.gravity_compensation:
            quantity, reference = "final x_e", "x_d"
            deviation, tolerance = np.abs(x_rest - x_d).max(), 1e-4
            how = "J^T Kp (x_d - x) + g rests at x = x_d"
        else:
            J = _J_P(robot, data, q_rest)
            g = pin.computeGeneralizedGravity(robot.model, data, q_rest)
            g_A = np.linalg.solve(J.T, g)
            quantity, reference = "Kp (x_d - x*) - g_A(q*)", "0"
            deviation = np.abs(gains["Kp"] @ (x_d - x_rest) - g_A).max()
            tolerance = 1e-3 * max(1.0, np.abs(g_A).max())
            how = "without compensation J^T Kp (x_d - x*) = g(q*), so Kp (x_d - x*) = g_A"
    elif name == "operational_inverse_dynamics":
        quantity, reference = "largest tracking error", "0 (sampling only)"
        deviation, tolerance = np.abs(sim.signals["x_d"] - sim.x).max(), 1e-3
        how = "x~'' + Kd x~' + Kp x~ = 0 with the true model"
    elif "steady_x_e" in result.metrics:
        predicted = np.asarray(result.metrics["predicted_steady_x_e"], dtype=float)
        quantity, reference = "steady x_e", "the spring balance (Kp, K, x_r recorded)"
        deviation = np.abs(np.asarray(result.metrics["steady_x_e"]) - predicted).max()
        tolerance = 5e-4
        how = "Kp (x_d - x_e) = K n n^T (x_e - x_r) at rest; f_e = f_d under force control"
        if "f_d" in result.sim.signals:
            f_d = np.asarray(config.f_d, dtype=float)
            quantity, reference = "steady f_e", "f_d"
            deviation = np.abs(sim.h_e[steady].mean(axis=0) - f_d).max()
            tolerance = 1e-3 * max(1.0, np.linalg.norm(f_d))
            how = "the integral force loop makes f_e = f_d at rest"
    elif "desired_force" in result.metrics:  # force control on an arm's pose task
        env = result.environment
        n = np.asarray(env["normal"], dtype=float) / np.linalg.norm(env["normal"])
        f_d = float(result.metrics["desired_force"])
        steady = float((sim.h_e[steady] @ n).mean())  # the logged force, not the runner's mean
        quantity, reference = "steady n^T f_e", "f_d (recorded)"
        deviation, tolerance = abs(steady - f_d), 1e-3 * max(1.0, abs(f_d))
        how = "the integral force loop makes f_e = f_d along n at rest"
    elif "steady_x_e_along_n" in result.metrics:  # the pose task on an arm
        metrics = result.metrics
        quantity, reference = "steady n^T x_e", "the spring balance along n (recorded gains)"
        deviation = abs(metrics["steady_x_e_along_n"] - metrics["predicted_steady_x_e_along_n"])
        tolerance = 5e-4
        how = "Kp,pos (x_d - x_e) = K n n^T (x_e - x_r) at rest"
    else:
        return []
    return [
        make_check(f"{result.spec.section}/{name}", str(result.spec.section), quantity,
                   reference, float(deviation), float(deviation), tolerance, how)
    ]  # fmt: skip


def _pose_pd(result: Any, robot: Robot, q_rest: np.ndarray) -> Check:
    """§9 on a pose task: at rest x_e = x_d (with g), else the law's torque at rest (its
    recorded gains, the posture term with the damped J_A^# the JSON states) equals g(q*)."""
    from ppp_pin.control.task import task_error
    from ppp_pin.state import RobotState

    config = result.config
    state = RobotState(robot, q_rest)
    error = task_error(config.x_d, state.task_pose("pose"), "pose")
    if config.gravity_compensation:
        quantity, reference, how = "final x_d - x_e (pose)", "0", "g + J_A^T Kp x~ rests at x~ = 0"
        deviation, tolerance = float(np.abs(error).max()), 1e-4
    else:
        J = state.task_jacobian("pose")
        Kp = np.asarray(result.controller["Kp"], dtype=float)
        tau = J.T @ Kp @ error  # the law's torque at rest, q̇ = 0, written out from its gains
        how = "without compensation, at rest J_A^T Kp x~ = g(q*)"
        posture = result.controller.get("q_posture")
        if posture is not None:  # + (I - J_A^T J_A#^T) tau_0, J_A# damped as the JSON states
            B_inv_JT = np.linalg.solve(state.B, J.T)
            mu = J @ B_inv_JT
            mu_min = float(np.linalg.eigvalsh(0.5 * (mu + mu.T))[0])
            mu_0 = float(result.controller["singular_threshold"])
            delta2 = mu_0 * (1.0 - max(mu_min, 0.0) / mu_0) ** 2 if mu_min < mu_0 else 0.0
            J_sharp = np.linalg.solve(mu + delta2 * np.eye(len(mu)), B_inv_JT.T).T
            K_null = np.asarray(result.controller["K_null"], dtype=float)
            offset = q_rest - np.asarray(posture, dtype=float)
            tau_0 = -(K_null @ offset if K_null.ndim == 2 else K_null * offset)
            tau = tau + tau_0 - J.T @ (J_sharp.T @ tau_0)
            how += " + (I - J_A^T J_A#^T) tau_0(q*), J_A# damped below mu0 as recorded"
        g = state.g
        quantity, reference = "J_A^T Kp x~(q*) [+ null-space term] - g(q*)", "0"
        deviation = float(np.abs(tau - g).max())
        tolerance = 1e-3 * max(1.0, float(np.abs(g).max()))
    section = str(result.spec.section)
    return make_check(f"{section}/{result.name}", section, quantity, reference, deviation,
                      deviation, tolerance, how)  # fmt: skip


def _motion(result: Any, robot: Robot) -> Check:
    """B q̈ + n = τ − J_Pᵀ h_e at four rows of the log."""
    sim = result.sim
    data = robot.model.createData()
    rows = np.linspace(1, len(sim.t) - 2, 4).astype(int)
    contact = np.flatnonzero(np.linalg.norm(sim.h_e, axis=1) > 0)
    if contact.size > 2:
        rows[-1] = contact[contact.size // 2]
    worst, scale = 0.0, 1.0
    for row in rows:
        q, dq = sim.q[row], sim.dq[row]
        ddq = (sim.dq[row + 1] - dq) / sim.settings.dt
        n = pin.rnea(robot.model, data, q, dq, np.zeros(robot.nv)) + robot.model.damping * dq
        rhs = sim.tau[row] - _J_P(robot, data, q).T @ sim.h_e[row]
        worst = max(worst, float(np.abs(_B(robot, data, q) @ ddq + n - rhs).max()))
        scale = max(scale, float(np.abs(rhs).max()))
    exact = sim.settings.integrator == "euler" and not sim.limit_events
    return make_check(
        f"eom/{result.name}", str(result.spec.section), "B ddq + n - (tau - J_P^T h_e)",
        "0 at four logged rows", worst, worst, (1e-9 if exact else 1e-2) * scale,
        "CRBA, RNEA + joint damping, J_P of the end effector; ddq from the semi-implicit "
        "Euler log",
    )  # fmt: skip


def experiment_checks(results: Mapping[str, Any]) -> list[Check]:
    """The steady state and the logged equations of motion of every derived run."""
    checks: list[Check] = []
    for result in results.values():
        if result.robot_load is None:
            continue
        robot = _robot(result)
        checks += [*_final(result, robot), _motion(result, robot)]
    return checks
