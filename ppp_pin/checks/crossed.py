"""The checks every robot gets: each model quantity from two (or three) independent
derivations, and every run against its theory and its equations of motion. Each comparison is
a :class:`~ppp_pin.checks.Check` (``printed`` is the reference derivation, ``computed``
ppp-pin's), status ``"pass"`` or ``"fail"``, or ``"skipped"`` for sympy checks whose derivation
ran out of its time budget (a visible row, counted neither as a pass nor as a failure).

Model quantities (:func:`model_checks`), at ``STATES`` = 5 seeded configurations inside the
joint box:

- B(q): CRBA against the columns of RNEA (B e_i = RNEA(q, 0, e_i) − g(q)), and against the
  sympy Lagrangian (:func:`ppp_pin.symbolic.derive_chain`, up to 4 joints, within the
  symbolic time budget of the model sections);
- g(q): RNEA(q, 0, 0) against the finite-difference gradient of the potential energy, and
  against sympy's ∂U/∂q;
- C(q, q̇): Pinocchio's Coriolis matrix against RNEA (C q̇ = RNEA(q, q̇, 0) − g without the
  damping), Ḃ − 2C skew-symmetric with Ḃ by central differences, and sympy's Christoffel C;
- J_P(q): Pinocchio's frame Jacobian against central differences of the forward kinematics,
  and against sympy's ∂p_E/∂q;
- B_A, g_A of the position task (square J_P only): the general formulas
  (:func:`ppp_pin.dynamics.operational_space`) against sympy.

Runs (:func:`experiment_checks`, one dispatcher): each claim its experiment declares
(``ExperimentSpec.claims``, :data:`CLAIMS`) from the steady values of its log (the steady
window of :mod:`ppp_pin.settling`), its recorded gains and its own robot — PD + g reaches q_d;
without g K_p (q_d − q*) = g(q*); inverse dynamics tracks; the mismatched model's error
e = (B̂ K_p)⁻¹ (g − ĝ); the sinusoid's error settles on a periodic lag; the adaptive
error shrinks; operational PD reaches
x_d, or K_P (x_d − x*) = g_A(q*) without g; the spring balances of sections 11-13; f_e = f_d
and the steady identities of sections 14-15 — and, for every run, the equations of motion in
the log at four rows: B(q_k) q̈_k + n(q_k, q̇_k) = τ_k − J_P(q_k)ᵀ h_e,k (q̈_k from the
semi-implicit Euler log). The report's own runs on the report's PPP
(:func:`ppp_pin.checks.printed.applies`) speak in the report's voice: ids of the subsection
that prints the figure (``"6.1/joint_pd_gravity"``), the printed claim and its tolerance.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from functools import partial
from typing import Any

import numpy as np
import pinocchio as pin

from ppp_pin import settling
from ppp_pin.checks import printed
from ppp_pin.checks.check import Check, make_check
from ppp_pin.robot import Robot, load_robot, urdf_path
from ppp_pin.sim.environment import spring_balance

__all__ = ["CLAIMS", "experiment_checks", "model_checks"]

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
    a failure (:func:`ppp_pin.checks.summarize` counts them apart).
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


# --- the runs ----------------------------------------------------------------------------------


def _robot(result: Any) -> Robot:
    """The robot the run simulated: ``robot_load``'s, or the packaged URDF of its name."""
    robot = (load_robot(**result.robot_load) if result.robot_load is not None
             else load_robot(urdf_path(result.robot)))  # fmt: skip
    gravity = (result.setup or {}).get("gravity")
    if gravity is not None:
        robot.model.gravity = pin.Motion(np.asarray(gravity, dtype=float), np.zeros(3))
    return robot


class _Run:
    """A run with its robot, its steady values and the voice its checks speak in: the report's
    (:data:`~ppp_pin.checks.printed.SUBSECTIONS` ids, the printed claim and its tolerance) for
    the report's own set-up on the report's page (``report``), else the crossed one."""

    def __init__(self, result: Any, report: bool) -> None:
        self.result, self.sim, self.config = result, result.sim, result.config
        self.robot = _robot(result)
        self.data = self.robot.model.createData()
        self.report = report and result.setup is None
        self.window = settling.steady_window(len(self.sim.t), self.sim.settings.dt)
        self.q, self.x = self.steady(self.sim.q), self.steady(self.sim.x)
        self.f = self.steady(self.sim.h_e)

    def steady(self, log: np.ndarray) -> np.ndarray:
        """The mean of a logged signal over the steady window (:mod:`ppp_pin.settling`)."""
        return np.asarray(log)[self.window].mean(axis=0)

    def signal(self, name: str) -> np.ndarray:
        return self.steady(self.sim.signals[name])

    def gain(self, key: str) -> np.ndarray:
        return np.asarray(self.result.controller[key], dtype=float)

    def gravity(self, q: np.ndarray) -> np.ndarray:
        return np.asarray(pin.computeGeneralizedGravity(self.robot.model, self.data, q)).copy()

    def check(
        self, quantity: str, reference: str, computed: Any, deviation: float, tolerance: float,
        how: str, report: tuple[Any, ...] | None = None, suffix: str = "",
    ) -> Check:
        """The check of one claim. ``report``: (the report's words, its tolerance[, the
        deviation it is judged on[, the name in its id]]), used in the report's voice."""
        section, name = str(self.result.spec.section), self.result.name
        if self.report and report is not None:
            section = printed.SUBSECTIONS[self.result.spec.section]
            reference, tolerance, *rest = report
            deviation = rest[0] if rest and rest[0] is not None else deviation
            name = rest[1] if len(rest) > 1 else name
        return make_check(f"{section}/{name}{suffix}", section, quantity, reference, computed,
                          float(deviation), float(tolerance), how)  # fmt: skip


def _rest(run: _Run) -> list[Check]:
    """§6, joint PD: at rest q* = q_d with gravity compensation, else K_p (q_d − q*) = g(q*),
    q* = q_d − K_p⁻¹ g(q*) with g at the rest (not at q_d: they differ where g depends on q)."""
    q_d = np.asarray(run.config.q_d, dtype=float)
    if run.config.gravity_compensation:
        expected, reference, claim = q_d, "q_d", "the desired pose is reached"
        how = "tau = g + Kp (q_d - q) - Kd dq rests at q = q_d"
    else:
        expected = q_d - np.linalg.solve(run.gain("Kp"), run.gravity(run.q))
        reference, claim = "q_d - Kp^-1 g(q*)", "the end effector 'falls' (joint 2 only)"
        how = "without compensation the PD rests where Kp (q_d - q*) = g(q*) (recorded Kp)"
    return [run.check("steady q [m or rad]", reference, run.q,
                      np.abs(expected - run.q).max(), 1e-5, how, (claim, 1e-6))]  # fmt: skip


def _tracking(run: _Run) -> list[Check]:
    """§7 and §10, inverse dynamics with the true model: e'' + K_d e' + K_p e = 0 tracks."""
    signals, task = run.sim.signals, "x_d" in run.sim.signals
    actual, desired = (run.sim.x, signals["x_d"]) if task else (run.sim.q, signals["q_d"])
    error = float(np.abs(desired - actual).max())
    claim = "the trajectory is followed" if task else "a perfect match"
    return [run.check("largest tracking error over the run [m or rad]", "0 (sampling only)",
                      error, error, 1e-3, "the logged trajectory against its reference; with "
                      "the true model only the sampling of the 1 ms zero-order hold remains",
                      (claim, 1e-4))]  # fmt: skip


def _mismatch(run: _Run) -> list[Check]:
    """§7, a mismatched model B̂ = s B, ĝ = s g: at rest B̂(q) K_p e + ĝ(q) = g(q) at the
    final q, e = (B̂ K_p)⁻¹ (g − ĝ) (report figure 10)."""
    scale = float(run.result.model_mismatch["mass_scale"])
    q = run.sim.q[-1]
    B, g = _B(run.robot, run.data, q), run.gravity(q)
    expected = np.linalg.solve(scale * B @ run.gain("Kp"), g - scale * g)
    error = run.sim.signals["q_d"][-1] - q
    return [run.check("final error q_d - q [m or rad]", "(B_hat Kp)^-1 (g - g_hat)", error,
                      np.abs(expected - error).max(), 1e-5, "at rest B_hat Kp e + g_hat = g "
                      "with the law's scaled masses, at the final q",
                      ("joint 2 does not follow perfectly (the others do)", 1e-5, None,
                       "mismatch"))]  # fmt: skip


def _tail(run: _Run, claim: str | None = None) -> list[Check]:
    """§8 (adaptive): the tracking error shrinks, its largest value over
    the last 2 s below 0.95 times its largest over the run on every joint; the report's
    ``claim`` (the link follows): below 2e-3 over the last 2 s."""
    error = np.abs(run.sim.signals["q_d"] - run.sim.q)
    tail = error[settling.tracking_tail(run.sim.t)].max(axis=0)
    ratio = float(np.max(tail / np.maximum(error.max(axis=0), 1e-12)))
    report = None if claim is None else (claim, 2e-3, float(tail.max()))
    return [run.check("largest tracking error over the last 2 s / over the run", "< 0.95 "
                      "(it settles)", tail, ratio, 0.95, "Slotine-Li: sigma -> 0 makes the "
                      "tracking error vanish (Barbalat)", report)]  # fmt: skip


def _periodic(run: _Run) -> list[Check]:
    """§6, PD on a sinusoid of period T = 2π/ω: the transient dies and the error settles on a
    periodic lag (a PD without feedforward cannot track a moving reference exactly): e(t) =
    e(t − T) over the later half of the samples beyond t_0 + T, within 5 % of the largest |e|."""
    sim = run.sim
    error = sim.signals["q_d"] - sim.q
    lag = round(2 * np.pi / run.config.omega / sim.settings.dt)
    late = np.arange(len(sim.t))[(lag + len(sim.t)) // 2:]
    if late.size == 0 or lag == 0:
        return [Check(f"{run.result.spec.section}/{run.result.name}", str(run.result.spec.section),
                      "e(t) - e(t - T)", "periodic", "-", float("nan"), 0.05, "skipped",
                      "skipped (the run is shorter than one period of the reference)")]
    drift = float(np.abs(error[late] - error[late - lag]).max() / max(np.abs(error).max(), 1e-12))
    return [run.check("|e(t) - e(t - T)| / largest |e| over the end of the run", "0 (a periodic "
                      "lag)", drift, drift, 0.05, "the closed loop forgets its start: the error "
                      "repeats with the reference's period 2 pi / omega")]  # fmt: skip


def _task_rest(run: _Run) -> list[Check]:
    """§9, operational PD: at rest x* = x_d with gravity compensation, else
    K_p (x_d − x*) = g_A(q*) = J_P(q*)⁻ᵀ g(q*); a pose task: :func:`_pose_rest`."""
    x_d = np.asarray(run.config.x_d, dtype=float)
    if len(x_d) == 6:
        return [_pose_rest(run)]
    if run.config.gravity_compensation:
        expected, reference, claim = x_d, "x_d", "the desired pose is reached"
        how = "J^T Kp (x_d - x) + g rests at x = x_d"
    else:
        g_A = np.linalg.solve(_J_P(run.robot, run.data, run.q).T, run.gravity(run.q))
        expected = x_d - np.linalg.solve(run.gain("Kp"), g_A)
        reference, claim = "x_d - Kp^-1 g_A(q*)", "z falls"
        how = "without compensation J^T Kp (x_d - x*) = g(q*): x* = x_d - Kp^-1 g_A(q*)"
    return [run.check("steady end-effector position [m]", reference, run.x,
                      np.abs(expected - run.x).max(), 1e-4, how, (claim, 1e-6))]  # fmt: skip


def _pose_rest(run: _Run) -> Check:
    """§9 on a pose task: at rest x_e = x_d (with g), else the law's torque at rest (its
    recorded gains, the posture term with the damped J_A^# the JSON states) equals g(q*)."""
    from ppp_pin.control.task import task_error
    from ppp_pin.state import RobotState

    config, controller, q_rest = run.config, run.result.controller, run.q
    state = RobotState(run.robot, q_rest)
    error = task_error(config.x_d, state.task_pose("pose"), "pose")
    if config.gravity_compensation:
        quantity, reference, how = "final x_d - x_e (pose)", "0", "g + J_A^T Kp x~ rests at x~ = 0"
        deviation, tolerance = float(np.abs(error).max()), 1e-4
    else:
        J = state.task_jacobian("pose")
        tau = J.T @ run.gain("Kp") @ error  # the law's torque at rest, written out from its gains
        how = "without compensation, at rest J_A^T Kp x~ = g(q*)"
        posture = controller.get("q_posture")
        if posture is not None:  # + (I - J_A^T J_A#^T) tau_0, J_A# damped as the JSON states
            B_inv_JT = np.linalg.solve(state.B, J.T)
            mu = J @ B_inv_JT
            mu_min = float(np.linalg.eigvalsh(0.5 * (mu + mu.T))[0])
            mu_0 = float(controller["singular_threshold"])
            delta2 = mu_0 * (1.0 - max(mu_min, 0.0) / mu_0) ** 2 if mu_min < mu_0 else 0.0
            J_sharp = np.linalg.solve(mu + delta2 * np.eye(len(mu)), B_inv_JT.T).T
            K_null = run.gain("K_null")
            offset = q_rest - np.asarray(posture, dtype=float)
            tau_0 = -(K_null @ offset if K_null.ndim == 2 else K_null * offset)
            tau = tau + tau_0 - J.T @ (J_sharp.T @ tau_0)
            how += " + (I - J_A^T J_A#^T) tau_0(q*), J_A# damped below mu0 as recorded"
        quantity, reference = "J_A^T Kp x~(q*) [+ null-space term] - g(q*)", "0"
        deviation = float(np.abs(tau - state.g).max())
        tolerance = 1e-3 * max(1.0, float(np.abs(state.g).max()))
    return run.check(quantity, reference, error, deviation, tolerance, how)


def _balance(run: _Run) -> list[Check]:
    """§11-13: the spring balance (:func:`~ppp_pin.environment.spring_balance`) of the
    recorded stiffness (K_pt of a compliant frame, else K_p) toward x_d against the plane,
    its contact force K (x_e − x_r), and a compliant frame x_t at rest on x_e."""
    env, signals = run.sim.environment, run.sim.signals
    key = "Kpt" if "Kpt" in run.result.controller else "Kp"
    x_d = run.signal("x_d")
    free = env.penetration(x_d) <= 0
    expected = spring_balance(run.gain(key)[:3, :3], x_d, env)
    f_expected, f_rest = float(env.n @ env.force(expected)), float(run.f @ env.n)
    rows = [
        run.check("steady end-effector position [m]", "the spring balance", run.x,
                  np.abs(expected - run.x).max(), 5e-4,
                  f"x_e = x_d + ({key} + K n n^T)^-1 K n n^T (x_r - x_d) in contact (recorded "
                  "gains and environment), x_d in free motion",
                  ("x_d" if free else f"between x_r and x_d (balance with {key})", 1e-6)),
        run.check("steady contact force n^T f_e [N]", "K (x_e - x_r) at the balance", f_rest,
                  abs(f_rest - f_expected), 5e-4 * env.stiffness,
                  "the balance's force, K (x_e - x_r)",
                  ("0" if free else "K (x_e - x_r)", 1e-4), "/force"),
    ]
    if "x_t" in signals:
        gap = float(np.abs(run.signal("x_t") - run.x).max())
        rows.append(run.check("compliant frame at rest |x_t - x_e| [m]", "0", gap, gap, 5e-4,
                              "the inner motion loop at steady state", ("x_t = x_e", 1e-6),
                              "/x_t"))
    return rows  # fmt: skip


def _force(run: _Run, parallel: bool = False) -> list[Check]:
    """§14-15: the integral force loop makes n^T f_e = n^T f_d at rest; the steady identity
    K n nᵀ x_e = K n nᵀ x_r + f_d (§14) or x_e = x_d + x_F (§15, x_F the logged output of C_F),
    and x_d reached across n, (I − n nᵀ)(x_e − x_d) = 0 (§15)."""
    env = run.sim.environment
    n, K = env.n, env.stiffness
    f_d = float(run.signal("f_d") @ n)
    if parallel:
        x_d = run.signal("x_d")
        residual = run.x - (x_d + run.signal("x_F")[:3])
        printed_identity, identity_tol = "x_e = x_d + C_F(K(x_r - x_e) + f_d) (figure 35)", 5e-4
        how = "x_e against x_d + x_F, x_F the logged output of C_F"
    else:
        residual = K * np.outer(n, n) @ (run.x - env.rest_position) - run.signal("f_d")
        printed_identity, identity_tol = "K x_e = K x_r + f_d (figure 31)", 1e-3 * max(1, abs(f_d))
        how = "K x_e at rest against K x_r + f_d with the recorded K"
    f_e = float(run.f @ n)
    rows = [
        run.check("steady-state identity, component by component", "0", residual,
                  np.abs(residual).max(), identity_tol, how,
                  (printed_identity, 1e-6 * max(1.0, K)), "/identity"),
        run.check("steady contact force n^T f_e [N]", "n^T f_d", f_e, abs(f_e - f_d),
                  1e-3 * max(1.0, abs(f_d)), "the integral force loop makes f_e = f_d at rest",
                  (f"f_e = f_d = {f_d:g}", 1e-6), "/force"),
    ]
    if parallel:
        across = float(np.abs((np.eye(3) - np.outer(n, n)) @ (run.x - x_d)).max())
        rows.append(run.check("|(I - n n^T)(x_e - x_d)| across n [m]", "0", across, across, 5e-4,
                              "outside Image(K) the position loop alone acts",
                              ("x_d reached along x and z", 1e-6), "/position"))
    return rows  # fmt: skip


#: The report's claims an experiment can make (its spec's ``claims``), each checked on every
#: robot from the run's own log, recorded gains and robot.
CLAIMS: dict[str, Callable[[_Run], list[Check]]] = {
    "rest": _rest,
    "tracking": _tracking,
    "mismatch": _mismatch,
    "settles": _tail,
    "periodic": _periodic,
    "follows": partial(_tail, claim="the link follows the sinusoid"),
    "task_rest": _task_rest,
    "balance": _balance,
    "force": _force,
    "force_position": partial(_force, parallel=True),
}


def _motion(run: _Run) -> Check:
    """B q̈ + n = τ − J_Pᵀ h_e at four rows of the log."""
    sim, robot, data = run.sim, run.robot, run.data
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
        f"eom/{run.result.name}", str(run.result.spec.section), "B ddq + n - (tau - J_P^T h_e)",
        "0 at four logged rows", worst, worst, (1e-9 if exact else 1e-2) * scale,
        "CRBA, RNEA + joint damping, J_P of the end effector; ddq from the semi-implicit "
        "Euler log",
    )  # fmt: skip


def experiment_checks(results: Mapping[str, Any], report: bool = False) -> list[Check]:
    """Every run's claims (its spec's ``claims``, :data:`CLAIMS`) against its theory, and its
    logged equations of motion; ``report``: the page is the report's PPP's
    (:func:`ppp_pin.checks.printed.applies`), its own set-ups' claims in the report's voice."""
    checks: list[Check] = []
    for result in results.values():
        run = _Run(result, report)
        for claim in result.spec.claims:
            checks += CLAIMS[claim](run)
        checks.append(_motion(run))
    return checks
