"""Symbolic Lagrangian model of any serial robot (report sections 1-3 and 5), derived with sympy.

One derivation for every robot, the report's PPP included (:func:`derive_chain`). It starts
from the chain as Pinocchio loads it (each joint's constant placement and axis, each body's
mass, centre of mass and rotational inertia, written as exact numbers); nothing of the result
is typed in:

- direct kinematics B_T_frame(q) and, for an all-prismatic robot, the closed-form inverse
  kinematics of the end-effector position (§1.3, §1.4);
- centres of mass p_li, partial Jacobians J_Pi = ∂p_li/∂q and J_Oi (§2.1);
- the inertia matrix, translational and rotational parts (Siciliano et al., *Robotics*, ch. 7),

  .. math::
      B(q) = \\sum_i m_i J_{P_i}^T J_{P_i} + J_{O_i}^T R_i I_i R_i^T J_{O_i}

- the potential energy U = −Σ m_i g0ᵀ p_li with g0 a *direction* (no homogeneous 1, §2.2);
- Christoffel symbols of the first kind (§3.1, with the sign the printed report gets wrong)

  .. math::
      c_{ijk} = \\tfrac12 \\left(\\frac{\\partial b_{ij}}{\\partial q_k}
      + \\frac{\\partial b_{ik}}{\\partial q_j} - \\frac{\\partial b_{jk}}{\\partial q_i}\\right),
      \\qquad C_{ij} = \\sum_k c_{ijk} \\dot q_k

- g(q) = ∂U/∂q and τ = B q̈ + C q̇ + g (§3.2);
- the operational-space model of the position task x = p_E(q) (§5):
  B_A = J_A^{-T} B J_A^{-1}, C_A ẋ = J_A^{-T} C q̇ − B_A J̇_A q̇, g_A = J_A^{-T} g and
  u = B_A ẍ + C_A ẋ + g_A + u_e.

Every number is an exact rational (the decimal the file writes), so for the PPP C = 0 and
the rotational part of B are exactly zero, not merely small: B = diag(7.76, 4.88, 2),
g = (0, 47.8728, 0), U = 47.8728 d2 + 27.511164 (report §2-§3).

This module imports sympy; it is only loaded on demand.
"""

from __future__ import annotations

import contextlib
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType
from typing import Any

import numpy as np
import sympy as sp

from ppp_pin.errors import URDFError
from ppp_pin.model.bounded import NO_FORK, Within, can_fork, checked_budget
from ppp_pin.model.notation import cancelled

__all__ = [
    "CHAIN_STAGES",
    "MAX_SYMBOLIC_JOINTS",
    "NO_FORK",
    "STAGE_TITLES",
    "ChainModel",
    "chain_derivation",
    "christoffel_symbols",
    "coriolis_from_christoffel",
    "derive",
    "derive_chain",
    "symbolic_skip_reason",
]


def _exact(value: float, digits: int = 12) -> sp.Rational:
    """The decimal a file writes, as an exact rational (0.2 -> 1/5, 6e-17 -> 0)."""
    return sp.Rational(repr(round(float(value), digits) + 0.0))



def christoffel_symbols(B: sp.Matrix, q: Sequence[sp.Symbol]) -> sp.Array:
    """Christoffel symbols of the first kind of the inertia matrix B(q), shape (n, n, n).

    .. math::
        c_{ijk} = \\tfrac12 \\left(\\frac{\\partial b_{ij}}{\\partial q_k}
        + \\frac{\\partial b_{ik}}{\\partial q_j} - \\frac{\\partial b_{jk}}{\\partial q_i}\\right)

    (report §3.1 prints the last sign as "+", which is wrong.)
    """
    n = len(q)
    return sp.Array(
        [
            [
                [
                    sp.Rational(1, 2)
                    * (sp.diff(B[i, j], q[k]) + sp.diff(B[i, k], q[j]) - sp.diff(B[j, k], q[i]))
                    for k in range(n)
                ]
                for j in range(n)
            ]
            for i in range(n)
        ]
    )


def coriolis_from_christoffel(christoffel: sp.Array, dq: Sequence[sp.Symbol]) -> sp.Matrix:
    """C(q, q̇) with C_ij = Σ_k c_ijk q̇_k, so that Ḃ − 2C is skew-symmetric."""
    n = len(dq)
    return sp.Matrix(
        n, n, lambda i, j: sp.expand(sum(christoffel[i, j, k] * dq[k] for k in range(n)))
    )



#: Above this many moving joints the symbolic derivation is skipped (sympy's expressions and
#: their simplification grow too fast); the numeric quantities remain.
MAX_SYMBOLIC_JOINTS = 4

_SQRT_CONSTANTS = (sp.sqrt(2) / 2, sp.sqrt(3) / 2, sp.sqrt(2), sp.sqrt(3))


def _exact_entry(value: float) -> sp.Expr:
    """A float of a placement as an exact number: 0, ±1/2, ±√2/2, ±√3/2 ... when it is one
    (within 1e-12, what cos π/4 = 0.7071067811865476 is), else the decimal it writes."""
    value = float(value)
    for constant in _SQRT_CONSTANTS:
        for signed in (constant, -constant):
            if abs(value - float(signed)) < 1e-12:
                return signed
    return _exact(value)


def _exact_placement(placement: Any) -> sp.Matrix:
    """A Pinocchio SE3 as an exact 4x4 sympy matrix."""
    H = np.asarray(placement.homogeneous, dtype=float)
    return sp.Matrix(4, 4, [_exact_entry(v) for v in H.flat])


def _axis_rotation(axis: sp.Matrix, angle: sp.Symbol) -> sp.Matrix:
    """Rodrigues: the rotation by ``angle`` about the unit ``axis``."""
    ux, uy, uz = axis
    K = sp.Matrix([[0, -uz, uy], [uz, 0, -ux], [-uy, ux, 0]])
    return sp.eye(3) + sp.sin(angle) * K + (1 - sp.cos(angle)) * (K @ K)


class _TrigReducer:
    """Simplify polynomials and rational functions of cos q_i, sin q_i exactly and fast.

    Each revolute angle's cos and sin become symbols c, s; polynomials are expanded and every
    s^k (k ≥ 2) is rewritten with s² = 1 − c², so a polynomial has one normal form (degree
    ≤ 1 in each s); rational functions are normalised in numerator and denominator and
    cancelled. (sympy's trigsimp gives nicer text but takes ~30 s for a 3-DoF robot.)
    """

    def __init__(self, angles: Sequence[sp.Symbol]) -> None:
        self.cos = {a: sp.Symbol(f"_c_{a}", real=True) for a in angles}
        self.sin = {a: sp.Symbol(f"_s_{a}", real=True) for a in angles}
        self.forward = {**{sp.cos(a): c for a, c in self.cos.items()},
                        **{sp.sin(a): s for a, s in self.sin.items()}}  # fmt: skip
        self.back = {symbol: trig for trig, symbol in self.forward.items()}
        self.pairs = [(self.sin[a], self.cos[a]) for a in angles]

    def _polynomial(self, expr: sp.Expr) -> sp.Expr:
        expr = sp.expand(expr)
        for s_, c_ in self.pairs:
            if not expr.has(s_):
                continue
            poly = sp.Poly(expr, s_)
            expr = sp.expand(
                sum(
                    coeff * s_ ** (k % 2) * (1 - c_**2) ** (k // 2)
                    for (k,), coeff in poly.terms()
                )
            )
        return expr

    def __call__(self, expr: sp.Expr) -> sp.Expr:
        expr = sp.sympify(expr).subs(self.forward)
        numerator, denominator = sp.fraction(sp.together(expr))
        numerator, denominator = self._polynomial(numerator), self._polynomial(denominator)
        if denominator != 1:
            expr = sp.cancel(numerator / denominator)
            numerator, denominator = sp.fraction(expr)
            numerator, denominator = self._polynomial(numerator), self._polynomial(denominator)
            # Scale so that the denominator's leading coefficient is 1 (decimals in the text).
            symbols = sorted(denominator.free_symbols, key=str)
            lead = sp.Poly(denominator, *symbols).LC() if symbols else denominator
            expr = sp.expand(numerator / lead) / sp.expand(denominator / lead)
        else:
            expr = numerator
        return expr.subs(self.back)

    def matrix(self, M: sp.Matrix) -> sp.Matrix:
        return sp.Matrix(M).applyfunc(self)


@dataclass(frozen=True)
class ChainModel:
    """The model of report sections 1-5 of any serial robot, as sympy expressions.

    Symbols are the URDF's joint names (``q1``; the PPP's ``d1``), rates ``q1_dot``,
    accelerations ``q1_ddot`` [m or rad, /s, /s²]; task rates and accelerations ``dx``,
    ``ddx`` (``x1_dot`` ...) [m/s, m/s²] and the external task force ``u_e`` [N].

    Attributes:
        transforms: B_T_frame(q), 4x4, by the frame keys given to :func:`derive_chain` (§1.3).
        inverse_kinematics: q_i as functions of the position (x, y, z), for an all-prismatic
            robot (empty otherwise) (§1.4).
        J_A: the position Jacobian ∂p_E/∂q, (3, n) (§1.5).
        links, masses: the bodies with mass (a body is a joint's moving link with its fixed
            children merged, as Pinocchio builds it) and their masses m_i [kg].
        com_positions: p_li in the base frame, (3, 1) each; J_P, J_O: partial linear and
            angular Jacobians of the centres of mass, (3, n) (§2.1).
        B_rotational: Σ J_Oᵀ R I Rᵀ J_O; B the whole inertia matrix (§2.1).
        christoffel: c_ijk, (n, n, n) (§3.1); C: Coriolis and centrifugal matrix; g: gravity
            vector; tau: joint forces [N or N m] (§3.2). T, U: energies [J] (§2).
        B_A, C_A_xdot, g_A, u: operational-space model of the position task (§5); None
            (``notes`` says why) when the position Jacobian is not square and regular.
        gravity: g0 [m/s²] in the base frame.

    A derivation under a time budget (``derive_chain(..., budget=s)``) fills the fields
    stage by stage (:data:`CHAIN_STAGES`); the fields of the stages it did not reach are None
    and ``skipped`` names those stages with the reason.
    """

    q: sp.ImmutableMatrix
    dq: sp.ImmutableMatrix
    ddq: sp.ImmutableMatrix
    transforms: Mapping[str, sp.ImmutableMatrix]
    inverse_kinematics: Mapping[str, sp.Expr]
    J_A: sp.ImmutableMatrix
    gravity: sp.ImmutableMatrix
    dx: sp.ImmutableMatrix
    ddx: sp.ImmutableMatrix
    u_e: sp.ImmutableMatrix
    links: tuple[str, ...] | None = None
    masses: tuple[sp.Expr, ...] | None = None
    com_positions: tuple[sp.ImmutableMatrix, ...] | None = None
    J_P: tuple[sp.ImmutableMatrix, ...] | None = None
    J_O: tuple[sp.ImmutableMatrix, ...] | None = None
    B_rotational: sp.ImmutableMatrix | None = None
    B: sp.ImmutableMatrix | None = None
    christoffel: sp.Array | None = None
    C: sp.ImmutableMatrix | None = None
    g: sp.ImmutableMatrix | None = None
    tau: sp.ImmutableMatrix | None = None
    T: sp.Expr | None = None
    U: sp.Expr | None = None
    B_A: sp.ImmutableMatrix | None = None
    C_A_xdot: sp.ImmutableMatrix | None = None
    g_A: sp.ImmutableMatrix | None = None
    u: sp.ImmutableMatrix | None = None
    notes: tuple[str, ...] = ()
    skipped: Mapping[str, str] = field(default_factory=lambda: MappingProxyType({}))

    def missing(self, field_name: str) -> str | None:
        """Why ``field_name`` is None: the skipped stage that gives it (None if derived)."""
        for stage, fields in CHAIN_STAGES.items():
            if field_name in fields and stage in self.skipped:
                return self.skipped[stage]
        return None


#: The stages of :func:`derive_chain`, in order, and the :class:`ChainModel` fields each gives.
CHAIN_STAGES: Mapping[str, tuple[str, ...]] = MappingProxyType(
    {
        "kinematics": ("q", "dq", "ddq", "transforms", "inverse_kinematics",
                       "J_A", "gravity", "dx", "ddx", "u_e"),
        "inertia": ("links", "masses", "com_positions", "J_P", "J_O", "B_rotational", "B",
                    "U", "g", "T"),
        "coriolis": ("christoffel", "C", "tau"),
        "operational": ("B_A", "g_A"),
        "operational_coriolis": ("C_A_xdot", "u"),
    }
)  # fmt: skip

#: What each stage is, for the line that says which were skipped.
STAGE_TITLES: Mapping[str, str] = MappingProxyType(
    {
        "kinematics": "direct kinematics and J_A",
        "inertia": "centres of mass, J_P, J_O, B, T, U and g",
        "coriolis": "Christoffel symbols, C and tau",
        "operational": "B_A and g_A",
        "operational_coriolis": "C_A xdot and u",
    }
)

def _motion_subspace(joint: Any) -> np.ndarray:
    """The 1-DoF joint's axis twist S (6,), linear part first, in the joint frame."""
    joint_data = joint.createData()
    neutral = np.array([1.0, 0.0]) if joint.nq == 2 else np.zeros(joint.nq)  # continuous: θ = 0
    joint.calc(joint_data, neutral)
    return np.asarray(joint_data.S, dtype=float).reshape(6)


def _is_revolute(joint: Any) -> bool:
    return bool(np.linalg.norm(_motion_subspace(joint)[3:]) > 0.5)


def symbolic_skip_reason(model: Any) -> str | None:
    """Why :func:`derive_chain` cannot derive ``model`` (a Pinocchio model), or None."""
    moving = [(name, joint) for name, joint in zip(model.names[1:], model.joints[1:])]
    if len(moving) > MAX_SYMBOLIC_JOINTS:
        return (
            f"skipped: the symbolic derivation is done for up to {MAX_SYMBOLIC_JOINTS} moving "
            f"joints, this robot has {len(moving)} (the numeric quantities are given)"
        )
    odd = [name for name, joint in moving if joint.nv != 1]
    if odd:
        return (
            f"skipped: joint(s) {odd} are not revolute, continuous or prismatic "
            "(the numeric quantities are given)"
        )
    return None


def derive_chain(
    robot: Any,
    frames: Mapping[str, str],
    ee_frame: str | None = None,
    *,
    budget: float | None = None,
) -> ChainModel:
    """Derive B, C, g, the energies and the operational-space model of a serial robot.

    The chain is Pinocchio's (the URDF as loaded): each joint's constant placement, written
    with exact numbers, times its motion (Rodrigues' rotation about the joint axis, or a
    translation along it), so B_T_frame(q) is exact; each body's mass, centre of mass and
    rotational inertia about it (merged fixed children included). Then
    (Siciliano et al., *Robotics*, ch. 7):

    .. math::
        B = \\sum_i m_i J_{P_i}^T J_{P_i} + J_{O_i}^T R_i I_i R_i^T J_{O_i}, \\quad
        U = -\\sum_i m_i g_0^T p_{l_i}, \\quad g = \\partial U / \\partial q

    with J_O column k the world axis of revolute joint k when it carries body i; C from the
    Christoffel symbols; the position task x = p_E(q) with, for a square J_A,
    B_A = J_A^{-T} B J_A^{-1}, g_A = J_A^{-T} g, C_A ẋ = J_A^{-T} C q̇ − B_A J̇_A q̇ (q̇ = J_A⁻¹ ẋ).

    Args:
        robot: a :class:`ppp_pin.robot.Robot` with revolute and prismatic joints only and at
            most :data:`MAX_SYMBOLIC_JOINTS` of them (:func:`symbolic_skip_reason`).
        frames: output key (``"B_T_1"``) to frame name, for ``transforms``.
        ee_frame: the task frame (default the robot's end effector).
        budget: wall-clock limit [s] of the derivation, or None (no limit). With a budget the
            stages (:data:`CHAIN_STAGES`) run in a child process that is killed at the
            deadline: the stages finished by then are returned, the others are None and
            named in ``skipped`` (sympy cannot be interrupted safely within a process).

    Raises:
        URDFError: the robot cannot be derived (:func:`symbolic_skip_reason`), or the budget
            ended before the kinematics stage.
        InvalidArgumentError: ``budget`` is not a positive number.
    """
    with chain_derivation(robot, frames, ee_frame, budget=budget) as result:
        return result()


def derive(robot: str | Path | None = None) -> ChainModel:
    """The model of report sections 1-5 of ``robot``: :func:`derive_chain` with the frame keys
    of its DH table (:func:`ppp_pin.model.tables.frame_keys`), unbounded in time.

    Args:
        robot: a built-in name, a robot card (``.toml``) or a URDF path
            (:func:`ppp_pin.robots.resolve_robot`); ``None`` is the report's PPP, whose
            transforms are then B_T_0, B_T_1, B_T_2, B_T_E of its Table 1.

    Returns:
        The :class:`ChainModel`; for the PPP B = diag(7.76, 4.88, 2), C = 0,
        g = (0, 47.8728, 0), U = 47.8728 d2 + 27.511164 (report §2-§3).

    Raises:
        URDFError: the file is missing or malformed, or the robot cannot be derived
            (:func:`symbolic_skip_reason`).
    """
    from ppp_pin.model.tables import frame_keys
    from ppp_pin.robot import catalog as robots

    spec = "ppp" if robot is None else robot
    loaded = robots.resolve_robot(spec)
    return derive_chain(loaded, frame_keys(loaded, robots.robot_card(spec)))


@contextlib.contextmanager
def chain_derivation(
    robot: Any,
    frames: Mapping[str, str],
    ee_frame: str | None = None,
    *,
    budget: float | None = None,
) -> Iterator[Callable[[], ChainModel]]:
    """:func:`derive_chain` started now, its result asked for later: within the block the
    caller computes other things (the numeric sections) while the child process derives;
    the function the block gets returns the :class:`ChainModel`, waiting at most until the
    deadline (``budget`` seconds after the start). Leaving the block kills and reaps the
    child whatever happened. Raises as :func:`derive_chain`."""
    reason = symbolic_skip_reason(robot.model)
    if reason is not None:
        raise URDFError(reason)
    stages = _chain_stages(robot, frames, ee_frame)
    if budget is not None and not can_fork():
        checked_budget(budget)
        note = (f"the symbolic budget of {budget:g} s is not applied: this platform has "
                f"{NO_FORK}, so it ran unbounded")
        yield lambda: _chain_model(dict(stages), {}, note)
        return
    if budget is None:
        yield lambda: _chain_model(dict(stages), {})
        return
    within = Within(stages, budget, tuple(CHAIN_STAGES))
    try:
        yield lambda: _chain_model(*within.collect())
    finally:
        within.close()



def _chain_model(
    derived: dict[str, Any], skipped: dict[str, str], note: str | None = None
) -> ChainModel:
    """The :class:`ChainModel` of the derived stages; ``note`` (a fact about the derivation
    itself) comes first in ``notes``."""
    fields: dict[str, Any] = {}
    for values in derived.values():
        fields.update(values)
    if "kinematics" not in derived:
        raise URDFError(skipped["kinematics"])
    fields["transforms"] = MappingProxyType(fields["transforms"])
    fields["inverse_kinematics"] = MappingProxyType(fields["inverse_kinematics"])
    fields["notes"] = (*([note] if note else []), *fields.get("notes", ()))
    return ChainModel(**fields, skipped=MappingProxyType(skipped))



def _chain_stages(robot: Any, frames: Mapping[str, str], ee_frame: str | None) -> Any:
    """The stages of :func:`derive_chain`, a generator of ``(stage, {field: value})``."""
    import pinocchio as pin

    BODY = pin.FrameType.BODY
    model = robot.model
    names = tuple(model.names[1:])
    q = sp.Matrix([sp.Symbol(name, real=True) for name in names])
    dq = sp.Matrix([sp.Symbol(f"{name}_dot", real=True) for name in names])
    ddq = sp.Matrix([sp.Symbol(f"{name}_ddot", real=True) for name in names])

    joint_T: list[sp.Matrix] = [sp.eye(4)]
    angles = [q[j - 1] for j in range(1, model.njoints) if _is_revolute(model.joints[j])]
    simplify = _TrigReducer(angles)
    _simplify = simplify.matrix
    axes_world: list[sp.Matrix | None] = [None]
    revolute: list[bool] = [False]
    for j in range(1, model.njoints):
        joint = model.joints[j]
        S = _motion_subspace(joint)
        is_revolute = _is_revolute(joint)
        axis = sp.Matrix([_exact_entry(v) for v in (S[3:] if is_revolute else S[:3])])
        motion = sp.eye(4)
        if is_revolute:
            motion[:3, :3] = _axis_rotation(axis, q[j - 1])
        else:
            motion[:3, 3] = axis * q[j - 1]
        parent = joint_T[model.parents[j]]
        before_motion = parent @ _exact_placement(model.jointPlacements[j])
        joint_T.append(_simplify(before_motion @ motion))
        axes_world.append(before_motion[:3, :3] @ axis)
        revolute.append(is_revolute)

    def frame_T(name: str) -> sp.Matrix:
        frame = model.frames[model.getFrameId(name)]
        return _simplify(joint_T[frame.parentJoint] @ _exact_placement(frame.placement))

    transforms = {key: sp.ImmutableMatrix(frame_T(name)) for key, name in frames.items()}
    n = len(names)
    g0 = sp.Matrix([_exact(v) for v in np.asarray(model.gravity.linear, dtype=float)])
    position = frame_T(ee_frame or robot.ee_frame)[:3, 3]
    J_A = _simplify(position.jacobian(q))
    dx = sp.Matrix(sp.symbols("x1_dot x2_dot x3_dot", real=True))
    ddx = sp.Matrix(sp.symbols("x1_ddot x2_ddot x3_ddot", real=True))
    u_e = sp.Matrix(sp.symbols("u_e1 u_e2 u_e3", real=True))
    inverse_kinematics: dict[str, sp.Expr] = {}
    if not any(revolute[1:]):  # affine in q: solve exactly
        task = sp.Matrix(sp.symbols("x y z", real=True))
        solution = sp.solve(list(position - task), list(q), dict=True)
        if len(solution) == 1 and all(qi in solution[0] for qi in q):
            inverse_kinematics = {str(qi): solution[0][qi] for qi in q}
    yield "kinematics", {
        "q": sp.ImmutableMatrix(q),
        "dq": sp.ImmutableMatrix(dq),
        "ddq": sp.ImmutableMatrix(ddq),
        "transforms": transforms,
        "inverse_kinematics": inverse_kinematics,
        "J_A": sp.ImmutableMatrix(J_A),
        "gravity": sp.ImmutableMatrix(g0),
        "dx": sp.ImmutableMatrix(dx),
        "ddx": sp.ImmutableMatrix(ddx),
        "u_e": sp.ImmutableMatrix(u_e),
    }

    links, masses, com_positions, J_P, J_O = [], [], [], [], []
    B_translational, B_rotational, U = sp.zeros(n, n), sp.zeros(n, n), sp.Integer(0)
    for j in range(1, model.njoints):
        body = model.inertias[j]
        if body.mass <= 0.0:
            continue
        mass = _exact(body.mass)
        T_j = joint_T[j]
        lever = sp.Matrix([_exact(v) for v in body.lever])
        inertia = sp.Matrix(3, 3, [_exact(v) for v in np.asarray(body.inertia).flat])
        p = _simplify(T_j[:3, :3] @ lever + T_j[:3, 3])
        J_p = _simplify(p.jacobian(q))
        J_o = sp.zeros(3, n)
        for k in model.supports[j][1:]:
            if revolute[k]:
                J_o[:, k - 1] = axes_world[k]
        R = T_j[:3, :3]
        B_translational += mass * J_p.T @ J_p
        B_rotational += J_o.T @ R @ inertia @ R.T @ J_o
        U += -mass * (g0.T @ p)[0, 0]
        body_frames = [f.name for f in model.frames if f.parentJoint == j and f.type == BODY]
        links.append(body_frames[0] if body_frames else names[j - 1])
        masses.append(mass)
        com_positions.append(sp.ImmutableMatrix(p))
        J_P.append(sp.ImmutableMatrix(J_p))
        J_O.append(sp.ImmutableMatrix(_simplify(J_o)))
    B_rotational = _simplify(B_rotational)
    B = _simplify(B_translational + B_rotational)
    U = simplify(U)
    g = _simplify(sp.Matrix([sp.diff(U, qi) for qi in q]))
    yield "inertia", {
        "links": tuple(links),
        "masses": tuple(masses),
        "com_positions": tuple(com_positions),
        "J_P": tuple(J_P),
        "J_O": tuple(J_O),
        "B_rotational": sp.ImmutableMatrix(B_rotational),
        "B": sp.ImmutableMatrix(B),
        "U": U,
        "g": sp.ImmutableMatrix(g),
        "T": simplify((dq.T @ B @ dq)[0, 0] / 2),
    }

    christoffel = christoffel_symbols(B, list(q))
    C = _simplify(coriolis_from_christoffel(christoffel, list(dq)))
    yield "coriolis", {
        "christoffel": christoffel,
        "C": sp.ImmutableMatrix(C),
        "tau": sp.ImmutableMatrix(_simplify(B @ ddq + C @ dq + g)),
    }

    det = simplify(J_A.det(method="berkowitz")) if J_A.shape == (3, 3) else sp.Integer(0)
    if det == 0:
        note = (
            f"symbolic operational space skipped: the position task's Jacobian is "
            f"{J_A.shape[0]}x{J_A.shape[1]}"
            + (" and singular" if J_A.shape == (3, 3) else " (not square)")
            + "; B_A = (J_A B^-1 J_A^T)^-1 is given numerically"
        )
        yield "operational", {"notes": [note]}
        yield "operational_coriolis", {"notes": [note]}
        return
    # J_A^-1 = adj(J_A) / det J_A: the numerators are polynomials in cos q, sin q, reduced
    # exactly; the common denominator is written once, factored (no rational-function cancel,
    # whose gcds take minutes on a general 3-R arm).
    adjugate = _simplify(J_A.adjugate(method="berkowitz"))
    # det = c D with c a number: c goes into the numerators (no leading 1/c^k in the text)
    scale, denominator = sp.factor(det).as_coeff_Mul()

    def over(numerator: sp.Matrix, power: int) -> sp.Matrix:
        """numerator / det^power as (numerator / c^power) / D^power."""
        return (numerator / scale**power).applyfunc(sp.expand) / denominator**power

    B_A_numerator = _simplify(adjugate.T @ B @ adjugate)
    g_A_numerator = _simplify(adjugate.T @ g)
    yield "operational", {
        "B_A": sp.ImmutableMatrix(over(B_A_numerator, 2).applyfunc(cancelled)),
        "g_A": sp.ImmutableMatrix(over(g_A_numerator, 1).applyfunc(cancelled)),
        "notes": ["operational space in q (x = p_E(q) has no closed-form inverse in general)"],
    }
    J_A_dot = sp.zeros(3, n)
    for k in range(n):
        J_A_dot += sp.diff(J_A, q[k]) * dq[k]
    # C_A xdot = J^-T C dq - B_A Jdot dq with dq = v / det, v = adj dx; C dq and Jdot dq are
    # quadratic in dq, so C_A xdot = (det adj^T C(v) v - num(B_A) Jdot(v) v) / det^4
    at_v = dict(zip(dq, adjugate @ dx))
    C_v = (C @ dq).subs(at_v, simultaneous=True)
    J_A_dot_v = (J_A_dot @ dq).subs(at_v, simultaneous=True)
    C_A_numerator = _simplify(det * adjugate.T @ C_v - B_A_numerator @ J_A_dot_v)
    C_A_xdot = over(C_A_numerator, 4)
    yield "operational_coriolis", {
        "C_A_xdot": sp.ImmutableMatrix(C_A_xdot),
        "u": sp.ImmutableMatrix(
            over(B_A_numerator @ ddx, 2) + C_A_xdot + over(g_A_numerator, 1) + u_e
        ),
    }
