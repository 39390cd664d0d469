"""The report's experiment families on any serial robot, with set-ups derived from the robot.

``experiments.run(name, robot=R)`` (``ppp-pin run NAME --robot R``) runs experiment ``name``
of sections 6-15 on robot R. On the PPP (``robot`` None or ``"ppp"``) the report's own set-up
runs, unchanged; on any other robot the set-up is derived from the robot by the rule below,
and the numbers the rule produced are recorded in ``NAME.json`` under ``"setup"`` (after
``--set`` overrides: marked ``"before_overrides"``, the values they made stale dropped,
:func:`follow_start`).

The rule, every number stated: its joint part (:func:`derive`) and the adaptive columns
(:func:`adaptive_parameters`) are computed here, its task part in
:mod:`~ppp_pin.experiments.derived_task` (``derive_task``,
``derive_pose``); what each family makes of them is the
family's own ``for_robot`` (its configuration class, beside its law and runner), with the
experiment's variant read from its own configuration (gravity compensation, the model's mass
scale, a plane beyond the target for the "free" variants):

- **Box.** The joint box is [q_lower, q_upper] from the URDF (a revolute range wider than 2π,
  or a continuous joint, is taken as [−π, π]); r = q_upper − q_lower. The inner box leaves a
  margin of ``MARGIN`` = 15 % of r on each side.
- **Samples.** B(q) and g(q) are sampled at ``SAMPLES`` = 64 configurations drawn uniformly
  (seed 0) from the inner box, plus the start and the target: b_i = max B_ii, ĝ_i = max |g_i|.
- **Targets.** Start q_s = q_lower + 0.6 r (off the middle, so that symmetric revolute ranges
  do not start at a stretched arm's q = 0); target q_d = q_s + Δ with
  Δ_i = min(0.2 r_i, 0.5 rad for a revolute joint, 0.6 (τ_max,i − ĝ_i) / K_p,i): q_s and
  q_d lie in [q_lower + 0.6 r, q_lower + 0.8 r], inside the box with a 20 % margin.
  Operational targets are reachable by construction: x_0 = FK(q_s), x_d = FK(q_d).
- **Joint gains** (§6, §7): bandwidth ω = ``OMEGA`` = 10 rad/s and damping ratio ζ = 1 at the
  heaviest inertia of the box: K_p,i = max(b_i ω², ĝ_i / (0.1 r_i)) (the second term keeps the
  sag without gravity compensation, K_p⁻¹ g, within 10 % of the range) and
  K_d,i = 2 ζ √(K_p,i b_i). The effort limits hold: at t = 0 the PD law asks
  K_p Δ ≤ 0.6 (τ_max − ĝ) over gravity, and for ζ ≥ 1 the demand only falls afterwards.
  The inverse-dynamics law has K_p = ω², K_d = 2 ζ ω on every joint.
- **Spline way points** (§7): q_s, q_s + Δ/2, q_d at t = 0, 1, 2 s; §6's sinusoid is
  q_s + Δ/2 + (Δ/2) sin(ω_r t) with ω_r = ω/5: both inside [q_s, q_d].
- **Adaptive control** (§8): Slotine–Li on the robot's own regressor
  (:class:`~ppp_pin.control.adaptive.PinocchioRegressor`) with the columns that matter: every
  inertial parameter whose regressor column does not vanish over the box (for an
  all-prismatic robot these are the link masses only; a revolute robot adds the first moments
  and rotational inertias it can feel), reduced to a linearly independent subset whose
  estimates converge (under persistent excitation) to the base parameters θ_base
  (:func:`adaptive_parameters`). Λ = 5 s⁻¹, K_D,i = 10 b_i, Γ_i = 10 / mean(Y_i²) over
  the samples (each column adapts at a similar rate), θ̂(0) = 0.8 θ. Reference: per joint the
  §6 sinusoid with ω_r,i = 1, 1.5, 2, ... rad/s (distinct, to excite the columns).
- **Operational families** (§9-15) run the position task with m = nv = 3 on a 3-DoF robot
  (this item and the next four) and the pose task on an arm of nv >= 6 joints (the item
  *Pose task on an arm* below); robots of 1, 2, 4 or 5 joints are refused
  (:class:`~ppp_pin.errors.ExperimentError`). The task Jacobian must be
  well conditioned on the way: σ_min(J_P) ≥ ``MIN_SIGMA`` = 0.02 m along the joint segment
  q_s → q_d (21 points), or the robot is refused. λ = max of λ_max(B_A) and ĝ_A = max |g_A|
  on the same points (where the task runs). Task gains:
  isotropic K_P = min(max(λ ω², ĝ_A / (0.25 |Δx|)), K_P,effort) [N/m] with K_P,effort the
  largest K_P for which |J_P(q_s)ᵀ K_P Δx|_i ≤ 0.6 (τ_max,i − ĝ_i); K_D = 2 ζ √(K_P λ).
  §10's inverse dynamics: K_P = ω², K_D = 2 ζ ω; way points x_0, FK(q_s + Δ/2), x_d at
  t = 0, 1.5, 3 s. With ω_A = √(K_P / λ) (below ω when the effort caps K_P) the PD and
  compliance runs last T = 20 / ω_A (3-15 s): the slowest pole of an overdamped direction is
  about ω_A / 2, so T is ten of its time constants (e⁻¹⁰ of the step remains). Impedance and
  admittance, whose splines end at 3 s, last 3 s + T.
- **Without gravity compensation** (``joint_pd_no_gravity``, ``operational_pd_no_gravity``)
  the stiffness must keep the sag K_P⁻¹ g inside the box: the joint K_p above already does;
  the task gains become K_P = max(K_P, ĝ_A / (0.25 |Δx|)) with K_D for ζ = 1, without the
  effort cap. These variants are not the nominal runs: where gravity takes most of an effort
  limit (the PPP's d2, 47.9 of 50 N), the critically damped sag asks up to about e⁻² = 14 %
  more than g on the way and the torque saturates briefly (recorded in the notes).
- **Contact plane** (§11-15): normal n = Δx / |Δx|, the direction the end effector travels
  (J_P is invertible on the way, so it can push along it); stiffness K = 2 K_P; rest position
  x_r = x_0 + 0.6 Δx, between start and target (contact variants), or x_0 + 1.2 Δx beyond the
  target (free variants). Impedance and admittance: M_d = M_t = λ, K_D, K_P as the task gains;
  admittance's inner motion loop K_P = (5 ω)², K_D = 10 ω. Force control: M_d = λ,
  K_P = λ (3 ω)², K_D = 2 · 2 · λ · 3 ω (ζ = 2), K_F = 5 / K, K_I a seventh of the stability
  bound K_D (1 + K_F K) / (M_d K), f_d = 0.05 K_P |Δx| along n against a plane at
  x_0 + 0.5 Δx; §15 holds x_d = x_0 across n.
- **Pose task on an arm** (nv >= 6: the UR5, the Panda). x = (p, φ), φ the ZYZ angles
  (m = 6); the laws and their runners are those of the ``ur5_*`` and ``panda_*`` experiments
  (:mod:`ppp_pin.experiments.arms`): J_A inverted by the dynamically consistent J_A^#, the
  orientation part of every law a PD / impedance on the wrapped ZYZ error φ_d − φ_e, forces
  along the position part only (h_A = (h_e, 0)); on a redundant arm (nv > 6) a null-space
  posture at q_s, K_null = 20 N m/rad, D_null = 5 N m s/rad (the Panda experiments'
  numbers). The rule:

  - *Way.* The joint segment q_s → q_s + Δ of the joint rule (21 points) must keep
    |sin θ| ≥ ``MIN_SIN_THETA`` = 0.3 (ZYZ regular) and μ_min = λ_min(J_A B⁻¹ J_Aᵀ) ≥
    ``SINGULAR_THRESHOLD`` = 0.02 (J_A^# undamped, the laws exact), or the arm is refused
    with the point and the value. λ_P, λ_O: the largest eigenvalues of the position
    [kg] and orientation [kg m²] blocks of B_A = (J_A B⁻¹ J_Aᵀ)⁻¹ on the segment.
  - *Gains.* Bandwidth ``ARM_OMEGA`` = 5 rad/s (half of ω: the wrists have 28 N m (UR5) and
    12 N m (Panda)), ζ = 1, per block: K_P = diag(λ_P ω², ×3, λ_O ω², ×3) [N/m, N m/rad],
    K_D = 2 ζ √(K_P λ): translational and rotational gains differ by λ_P / λ_O. ζ = 1 is
    per block: B_A couples position and orientation, and the coupled loop's worst mode has
    ζ ≈ 0.84 (largest eigenvalue of diag(λ_P, λ_O)^{-1/2} B_A diag(λ_P, λ_O)^{-1/2} about
    1.4 on the segment), so the PD runs overshoot by about 1 %.
  - *Targets.* The bandwidth is kept and the step shortened instead: q_d = q_s + κ Δ with
    κ the largest of 1, 0.8, 0.8², … (``STEP_SHRINK``) for which the PD's initial demand
    |J_A(q_s)ᵀ K_P x̃|_i ≤ 0.6 (τ_max,i − ĝ_i) on every joint, x̃ = FK(q_d) ⊖ FK(q_s)
    (angles wrapped); κ < 0.01 is refused. x_0 = FK(q_s), x_mid = FK(q_s + κΔ/2),
    x_d = FK(q_d), their angles unwrapped from x_0.
  - *Durations.* PD and compliance T = 20 / ω = 4 s (ten time constants of the slowest
    pole ω/2); splines (§10, 12, 13) through x_0, x_mid, x_d at t = 0, 1, 2 s, runs of
    2.5 s (§10, K_P = (2ω)², K_D = 4ζω) and 3.5 s (§12-13); §14-15 2 s.
  - *No gravity compensation.* The sag bounds s_P = max |g_A,pos| / k_P and
    s_O = max |g_A,ori| / k_O (g_A = J_A^{#T} g on the segment) are recorded; the variant's
    gains (and null-space gains) are c K_P, √c K_D with c = min(3, max(1, s_P / (|Δx_P| / 4),
    s_O / (|Δφ| / 4))) (``MAX_STIFFENING``: stiffer loops chatter at the effort limits with
    the 1 ms step). Not a nominal run: it saturates at the start, its sag leaves the
    segment where J_A^# is undamped (on the UR5 it passes the elbow singularity, μ_min ≈ 1e-6,
    and rests on the other elbow branch; the Panda rests at μ ≈ 0.011 < μ_0, where the
    null-space projector is damped), and the cap c = 3 is below the sag bound's ask.
  - *Plane* (§11-15): as on a 3-DoF robot with the position part of the step, n = Δx_P /
    |Δx_P|, K = 2 k_P, x_r = x_0 + 0.6 Δx_P (contact) or 1.2 Δx_P (free); impedance
    M_d = diag(λ_P, λ_O); admittance M_t = the same, K_Dt, K_Pt the task gains, inner loop
    (5ω)², 10ζω; force control M_d = diag(λ_P, λ_O), K_P = M_d (3ω)², K_D = 12 ω M_d,
    K_F = 5 / K, K_I a seventh of the bound 12 ω (1 + K_F K) / K on all six components,
    f_d = 0.05 k_P |Δx_P| along n against a plane at x_0 + 0.5 Δx_P; §15 holds x_d = x_0.
- ``joint_limits="stop"`` (rigid end stops) and ``torque_limit=None`` (the URDF's effort
  limits; 0 or absent: no saturation).

Which families run where (the built-in robots; tests/test_any_robot.py and
tests/test_arm_families.py run each): all 18 (``joint_*``, ``adaptive_*``, ``operational_*``,
``compliance_*``, ``impedance_*``, ``admittance_*``, ``force_control``,
``parallel_force_position``) on ``rrp``, ``rpr``, on the PPP with ``derive=True`` (or its
card path), and on ``ur5`` and ``panda`` (sections 9-15 with the pose task; the ``ur5_*``
and ``panda_*`` experiments are instances of the same pose families with their own
set-ups, run by the same ``run`` of their classes); ``link1dof`` is ``adaptive_1dof``'s
own robot (its report set-up); on it (and any 1-joint robot) the joint families and
``adaptive_ppp`` (Pinocchio's regressor, (1, p)) run. The joint damping is outside Pinocchio's
regressor: on a damped robot (link1dof, rrp, rpr) the law leaves F q̇_r uncompensated
(V̇ = −σᵀ (K_D + F) σ + σᵀ F q̇_r, tests/test_adaptive.py).
``ppp_pin.analysis.analyze(name, robot=R)`` (``ppp-pin analyze NAME --robot R``) analyses
each of these runs' closed loop.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Collection
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pinocchio as pin

from ppp_pin.control.adaptive import PinocchioRegressor
from ppp_pin.errors import ExperimentError
from ppp_pin.experiments.configuration import RunConfig
from ppp_pin.robot import Robot
from ppp_pin.state import RobotState

__all__ = [
    "Derivation",
    "adaptive_parameters",
    "derive",
    "derived_config",
    "families",
    "follow_start",
]

MARGIN = 0.15
SAMPLES = 64
OMEGA = 10.0
ZETA = 1.0
EFFORT_FRACTION = 0.6
ADAPTATION = 10.0


@dataclass(frozen=True)
class Derivation:
    """What :func:`derive` found for a robot (recorded in ``NAME.json`` as ``"setup"``).

    Vectors are per joint (nv,) [m or rad, kg or kg m², N or N m] unless said otherwise.
    """

    robot: str
    lower: np.ndarray
    upper: np.ndarray
    revolute: np.ndarray
    q_start: np.ndarray
    q_target: np.ndarray
    delta: np.ndarray
    b_max: np.ndarray
    g_max: np.ndarray
    effort: np.ndarray
    Kp: np.ndarray
    Kd: np.ndarray
    gravity: np.ndarray
    samples: np.ndarray = field(repr=False)

    def to_dict(self) -> dict[str, Any]:
        """The rule's inputs and outputs as JSON-able lists."""
        return {
            "rule": "ppp_pin.experiments.derived (module docstring)",
            "robot": self.robot,
            "margin": MARGIN,
            "samples": SAMPLES,
            "omega": OMEGA,
            "zeta": ZETA,
            "effort_fraction": EFFORT_FRACTION,
            "box_lower": self.lower.tolist(),
            "box_upper": self.upper.tolist(),
            "q_start": self.q_start.tolist(),
            "q_target": self.q_target.tolist(),
            "delta": self.delta.tolist(),
            "b_max": self.b_max.tolist(),
            "g_max": self.g_max.tolist(),
            "effort_limit": [v if math.isfinite(v) else "inf" for v in self.effort.tolist()],
            "joint_Kp": self.Kp.tolist(),
            "joint_Kd": self.Kd.tolist(),
            "gravity": self.gravity.tolist(),
        }


def _revolute(robot: Robot) -> np.ndarray:
    names = [joint.shortname() for joint in robot.model.joints[1:]]
    kinds = []
    for name in names:
        if "Prismatic" in name or name.startswith("JointModelP"):
            kinds.append(False)
        elif "Revolute" in name or name.startswith("JointModelR"):
            kinds.append(True)
        else:
            raise ExperimentError(
                f"robot {robot.name!r} has a joint of type {name}: the derived set-ups take "
                "revolute and prismatic joints only"
            )
    if robot.nq != robot.nv:
        raise ExperimentError(
            f"robot {robot.name!r} has nq = {robot.nq} != nv = {robot.nv} (continuous joints "
            "as unit complex numbers): the derived set-ups need one coordinate per joint"
        )
    return np.array(kinds, dtype=bool)


def _box(robot: Robot, revolute: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    lower = np.asarray(robot.q_lower, dtype=float).copy()
    upper = np.asarray(robot.q_upper, dtype=float).copy()
    wide = revolute & ((upper - lower > 2 * np.pi) | ~np.isfinite(upper - lower))
    lower[wide], upper[wide] = -np.pi, np.pi
    if not np.all(np.isfinite(upper - lower)) or np.any(upper <= lower):
        bad = [n for n, lo, up in zip(robot.joint_names, lower, upper) if not lo < up < np.inf]
        raise ExperimentError(
            f"robot {robot.name!r}: joints {bad} have no finite range; the derived set-ups need "
            "lower < upper limits on every prismatic joint"
        )
    return lower, upper


def derive(robot: Robot, name: str | None = None) -> Derivation:
    """The joint-space part of the rule (module docstring) for ``robot``.

    Raises:
        ExperimentError: a joint that is neither revolute nor prismatic, a prismatic joint
            without a finite range, or an effort limit too small to hold gravity.
    """
    revolute = _revolute(robot)
    lower, upper = _box(robot, revolute)
    span = upper - lower
    rng = np.random.default_rng(0)
    inner = rng.uniform(lower + MARGIN * span, upper - MARGIN * span, size=(SAMPLES, robot.nv))
    q_start = lower + 0.6 * span
    step = np.where(revolute, np.minimum(0.2 * span, 0.5), 0.2 * span)
    samples = np.vstack([inner, q_start, q_start + step])
    state = RobotState(robot, q_start)
    b_max = np.zeros(robot.nv)
    g_max = np.zeros(robot.nv)
    for q in samples:
        state.update(q)
        b_max = np.maximum(b_max, np.diag(state.B))
        g_max = np.maximum(g_max, np.abs(state.g))
    effort = np.asarray(robot.effort_limit, dtype=float)
    effort = np.where(effort > 0, effort, np.inf)
    Kp = np.maximum(b_max * OMEGA**2, g_max / (0.1 * span))
    room = EFFORT_FRACTION * (effort - g_max)
    if np.any(room <= 0):
        weak = [n for n, r in zip(robot.joint_names, room) if r <= 0]
        raise ExperimentError(
            f"robot {robot.name!r}: on joints {weak} gravity over the box (up to "
            f"{np.round(g_max, 3).tolist()}) takes all of the effort limits "
            f"{effort.tolist()}: no derived set-up can move them"
        )
    delta = np.minimum(step, room / Kp)
    Kd = 2 * ZETA * np.sqrt(Kp * b_max)
    return Derivation(
        robot=name or robot.name,
        lower=lower,
        upper=upper,
        revolute=revolute,
        q_start=q_start,
        q_target=q_start + delta,
        delta=delta,
        b_max=b_max,
        g_max=g_max,
        effort=effort,
        Kp=Kp,
        Kd=Kd,
        gravity=np.array(robot.model.gravity.linear, dtype=float),
        samples=samples,
    )


def vector(v: Any) -> tuple[float, ...]:
    """``v`` flattened to a tuple of floats (a configuration field)."""
    return tuple(float(x) for x in np.asarray(v, dtype=float).ravel())


def adaptive_parameters(robot: Robot, joint: Derivation) -> dict[str, Any]:
    """The regressor columns of the adaptive family and what their estimates converge to.

    Y (Pinocchio's joint torque regressor, 10 parameters per body) is sampled at the box
    samples with random q̇_r, q̈_r. Kept: the columns that do not vanish (mean Y_i² above
    1e-10 of the largest), and of those a linearly independent subset (QR with column
    pivoting of the normalised columns, rank at 1e-6). The dropped dependent columns are
    combinations of the kept ones, so
    Y θ = Y_kept θ_base with θ_base = least squares of Y_kept θ_base = Y θ (the base parameters
    the estimates can converge to; for an all-prismatic robot the masses themselves).
    ``span_residual`` is max |Y_kept θ_base − Y θ| over the samples [N or N m].
    """
    rng = np.random.default_rng(1)
    rows = []
    data = robot.model.createData()
    for q in joint.samples:
        v = rng.uniform(-1.0, 1.0, robot.nv) * joint.delta
        a = rng.uniform(-1.0, 1.0, robot.nv) * joint.delta * 4.0
        Y_k = pin.computeJointTorqueRegressor(robot.model, data, q, v, a)
        rows.append(np.asarray(Y_k).reshape(robot.nv, -1))  # eigenpy drops a size-1 axis
    Y = np.concatenate(rows)
    theta = PinocchioRegressor.all_parameters(robot)
    power = np.mean(Y**2, axis=0)
    columns = np.flatnonzero(power > 1e-10 * power.max())
    from scipy.linalg import qr

    normalised = Y[:, columns] / np.sqrt(power[columns])
    _, R, pivots = qr(normalised, mode="economic", pivoting=True)
    rank = int(np.sum(np.abs(np.diag(R)) > 1e-6 * abs(R[0, 0])))
    kept = sorted(int(c) for c in columns[pivots[:rank]])
    tau = Y @ theta
    theta_base = np.linalg.lstsq(Y[:, kept], tau, rcond=None)[0]
    return {
        "columns": kept,
        "theta_base": theta_base.tolist(),
        "gamma": (ADAPTATION / power[kept]).tolist(),
        "span_residual": float(np.abs(Y[:, kept] @ theta_base - tau).max()),
    }


def families() -> tuple[str, ...]:
    """The experiment names that run on any robot (sections 6-15): those whose family has a
    rule for another robot (``for_robot``)."""
    from ppp_pin import experiments

    return tuple(spec.name for spec in experiments.specs() if spec.config().derives)


#: The values of the ``setup`` record that follow from an overridable field: they no longer
#: describe the run once it is overridden (dotted: inside ``setup["task"]``).
_SETUP_FROM = {
    "q_start": ("q_start", "delta", "task.x_0"),
    "q_d": ("q_target", "delta"),
    "x_d": ("task.x_d", "task.x_mid"),
}


def follow_start(
    config: RunConfig, robot: Robot, overridden: Collection[str] = ()
) -> RunConfig:
    """``config`` with the values derived from its start recomputed for its ``q_start`` (after
    overrides): x_0 = FK(q_start) of a position-task family that has an ``x_0`` (the rest of
    the set-up is the derivation's, or the overrides').

    With ``overridden`` (the keys the user set) the ``setup`` record says so: it is the
    derivation's, made before the overrides (``"before_overrides"``: the keys), and the values
    that followed from an overridden field (:data:`_SETUP_FROM`: from q_start the start q_s,
    Δ = q_d − q_s and x_0 = FK(q_s); from q_d the target and Δ; from x_d the task's x_d and
    its midpoint) are dropped; the values the run used are the configuration's. (The gains
    stay: they are the derivation's, at its own start, and the run's unless overridden.)"""
    config = _record_overrides(config, overridden)
    if "x_0" not in {f.name for f in dataclasses.fields(config)}:
        return config
    from ppp_pin.experiments.configuration import start_of

    x_0 = vector(RobotState(robot, start_of(config, robot)).position)
    return config if x_0 == tuple(config.x_0) else dataclasses.replace(config, x_0=x_0)  # type: ignore[attr-defined]


def _record_overrides(config: RunConfig, overridden: Collection[str]) -> RunConfig:
    """``config`` whose ``setup`` says which keys were overridden after the derivation and has
    lost the values they made stale (:func:`follow_start`)."""
    setup = config.setup
    if not overridden or not setup:
        return config
    setup = {key: dict(value) if key == "task" else value for key, value in setup.items()}
    for key in overridden:
        for path in _SETUP_FROM.get(key, ()):
            *parent, name = path.split(".")
            (setup.get(parent[0], {}) if parent else setup).pop(name, None)
    setup["before_overrides"] = sorted(overridden)
    return dataclasses.replace(config, setup=setup)


def derived_config(
    base: RunConfig, name: str, robot: Robot, label: str | None = None, ee: str | None = None
) -> RunConfig:
    """The configuration of experiment ``name`` (default configuration ``base``) on ``robot``,
    by its family's rule (``base.for_robot``, the module docstring).

    Args:
        base: the experiment's default configuration: its family and variant (with or without
            gravity compensation, a model mismatch, a plane in or out of reach).
        name: the experiment's name (for the messages).
        robot: the loaded robot.
        label: how the robot was named (a built-in name or a path); default its name.
        ee: the end-effector frame as asked (recorded).

    Raises:
        ExperimentError: ``name`` has no derived set-up, or the robot does not fit the family.
    """
    if not base.derives:
        raise ExperimentError(
            f"experiment {name!r} runs on its own robot only; the experiments that run on any "
            f"robot are: {', '.join(families())}"
        )
    joint = derive(robot, label)
    setup = joint.to_dict()
    family, fields = base.for_robot(robot, joint, setup)
    family = family or type(base)
    common = {
        "robot": joint.robot,
        "ee": ee,
        "q_start": vector(joint.q_start),
        "joint_limits": "stop",
        "torque_limit": None,
    }
    return family(**{**common, **fields, "setup": setup})
