"""Symbolic Lagrangian model of the PPP (report sections 1-3 and 5), derived with sympy.

The derivation starts from two sources only: the DH table of the report
(:func:`ppp_pin.kinematics.dh_table`) and the link inertial data (mass, centre of mass,
rotational inertia) read from the URDF with yourdfpy. Nothing of the result is typed in:

- direct kinematics B_T_0 ... B_T_E in d1, d2, d3 (report §1.3) and the closed-form inverse
  kinematics of the end-effector position (§1.4);
- centres of mass p_li and partial Jacobians J_Pi = ∂p_li/∂q, angular Jacobians J_Oi from
  S(ω_i) = Ṙ_i R_iᵀ (§2.1);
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
  B_A = (J_A B⁻¹ J_Aᵀ)⁻¹, C_A ẋ = B_A J_A B⁻¹ C q̇ − B_A J̇_A q̇, g_A = B_A J_A B⁻¹ g and
  u = B_A ẍ + C_A ẋ + g_A + u_e.

Every number is an exact rational (the decimal the URDF or the table writes), so C = 0 and the
rotational part of B are exactly zero for the PPP, not merely small.

This module imports sympy and yourdfpy; it is only loaded on demand.
"""

from __future__ import annotations

import contextlib
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from fractions import Fraction
from pathlib import Path
from types import MappingProxyType
from typing import Any

import numpy as np
import sympy as sp

from ppp_pin import kinematics, rotations
from ppp_pin.errors import URDFError

__all__ = [
    "MAX_SYMBOLIC_JOINTS",
    "ChainModel",
    "LinkInertia",
    "SymbolicModel",
    "chain_derivation",
    "christoffel_symbols",
    "coriolis_from_christoffel",
    "derive",
    "derive_chain",
    "read_link_inertias",
    "readable",
    "symbolic_skip_reason",
    "to_text",
    "unicode_text",
]

#: Gravity acceleration of the report and of Pinocchio's default model [m/s²], base frame.
GRAVITY = (0.0, 0.0, -9.81)


def _exact(value: float, digits: int = 12) -> sp.Rational:
    """The decimal a file writes, as an exact rational (0.2 -> 1/5, 6e-17 -> 0)."""
    return sp.Rational(repr(round(float(value), digits) + 0.0))


def _angle(value: float) -> sp.Expr:
    """An angle [rad] as a rational multiple of π when it is one (-1.5707963... -> -π/2)."""
    ratio = Fraction(float(value) / np.pi).limit_denominator(24)
    if abs(float(ratio) * np.pi - float(value)) < 1e-12:
        return sp.pi * sp.Rational(ratio.numerator, ratio.denominator)
    return _exact(value)


def _dh_matrix(theta: sp.Expr, alpha: sp.Expr, a: sp.Expr, d: sp.Expr) -> sp.Matrix:
    """A = Rz(θ) Tz(d) Tx(a) Rx(α), symbolic (standard DH)."""
    cosines = sp.cos(theta), sp.sin(theta), sp.cos(alpha), sp.sin(alpha)
    return sp.Matrix(rotations.dh_entries(*cosines, a, d))


@dataclass(frozen=True)
class LinkInertia:
    """Inertial data of one moving link, as read from the URDF, in its DH frame.

    Attributes:
        link: URDF name of the link.
        joint: index of the joint variable that moves it (0 for d1).
        mass: m_i [kg], exact rational.
        com: centre of mass in the DH frame Σ_i [m], (3, 1).
        rotation: orientation of the URDF inertial frame in Σ_i, (3, 3).
        inertia: rotational inertia about the centre of mass in the inertial frame [kg m²].
    """

    link: str
    joint: int
    mass: sp.Rational
    com: sp.ImmutableMatrix
    rotation: sp.ImmutableMatrix
    inertia: sp.ImmutableMatrix


def _serial_chain(urdf: Any) -> list[Any]:
    """Moving joints of a serial URDF, from the base to the tip."""
    children: dict[str, list[Any]] = {}
    for joint in urdf.robot.joints:
        children.setdefault(joint.parent, []).append(joint)
    chain, link = [], urdf.base_link
    while link in children:
        if len(children[link]) > 1:
            names = [joint.name for joint in children[link]]
            raise URDFError(f"link {link!r} has several child joints {names}: not a serial chain")
        joint = children[link][0]
        chain.append(joint)
        link = joint.child
    return chain


def read_link_inertias(urdf: str | Path | None = None) -> tuple[LinkInertia, ...]:
    """Mass, centre of mass and inertia of every moving link of ``urdf``, read with yourdfpy.

    The centre of mass is expressed in the report's DH frame Σ_i of the link: the constant
    offset between the URDF link frame and Σ_i is measured at q = 0 (it is the identity for the
    packaged PPP, whose link frames are the DH frames). Links rigidly fixed after a joint
    (fixed joints) are attached to that joint's DH frame; links fixed to the base carry no
    dynamics and are skipped.

    Raises:
        URDFError: the file is missing or malformed, is not a serial chain, or does not have
            as many moving joints as the DH table.
    """
    import yourdfpy

    from ppp_pin.robot import urdf_path
    from ppp_pin.robot.urdf_checks import check_urdf_file

    path = urdf_path("ppp") if urdf is None else Path(urdf).expanduser().resolve()
    check_urdf_file(path)
    try:
        model = yourdfpy.URDF.load(
            str(path),
            load_meshes=False,
            build_collision_scene_graph=False,
            load_collision_meshes=False,
        )
    except Exception as exc:  # yourdfpy raises lxml, KeyError, ValueError...
        raise URDFError(f"yourdfpy cannot read {path}: {exc}") from exc
    table = kinematics.dh_table()
    n_joints = sum(row.joint is not None for row in table)
    moving = [joint for joint in _serial_chain(model) if joint.type != "fixed"]
    if len(moving) != n_joints:
        raise URDFError(
            f"{path.name} has {len(moving)} moving joints "
            f"{[joint.name for joint in moving]}, the DH table has {n_joints}"
        )
    model.update_cfg(np.zeros(len(model.actuated_joint_names)))
    dh_at_zero = list(kinematics.dh_chain(np.zeros(n_joints)).values())
    frame_of_joint = {}
    for row_index, row in enumerate(table):
        if row.joint is not None:
            frame_of_joint[row.joint] = dh_at_zero[row_index]
    links = {link.name: link for link in model.robot.links}
    children = {joint.parent: joint for joint in model.robot.joints}
    result = []
    for index, joint in enumerate(moving):
        link_name = joint.child
        while True:
            link = links[link_name]
            if link.inertial is not None and link.inertial.mass > 0:
                base_T_link = model.get_transform(link_name, model.base_link)
                dh_T_link = np.linalg.inv(frame_of_joint[index]) @ base_T_link
                dh_T_inertial = dh_T_link @ link.inertial.origin
                rotation = np.array(dh_T_inertial[:3, :3], dtype=float)
                inertia = np.array(link.inertial.inertia, dtype=float)
                result.append(
                    LinkInertia(
                        link=link_name,
                        joint=index,
                        mass=_exact(link.inertial.mass),
                        com=sp.ImmutableMatrix([_exact(v) for v in dh_T_inertial[:3, 3]]),
                        rotation=sp.ImmutableMatrix(3, 3, [_exact(v) for v in rotation.flat]),
                        inertia=sp.ImmutableMatrix(3, 3, [_exact(v) for v in inertia.flat]),
                    )
                )
            following = children.get(link_name)
            if following is None or following.type != "fixed":
                break
            link_name = following.child
    return tuple(result)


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


def _tidy(M: sp.Matrix) -> sp.Matrix:
    """Expand and cancel every entry: enough here, since no joint angle appears in a sin/cos."""
    return M.applyfunc(lambda entry: sp.cancel(sp.expand(entry)))


def _vee(S: sp.Matrix) -> sp.Matrix:
    return sp.Matrix([S[2, 1], S[0, 2], S[1, 0]])


@dataclass(frozen=True)
class SymbolicModel:
    """The PPP's model of report sections 1-5 as sympy expressions (exact rationals).

    Joint variables q = (d1, d2, d3) [m], their rates ``dq`` [m/s] and accelerations ``ddq``
    [m/s²]; task variables x = (x1, x2, x3) = end-effector position [m] with ``dx``, ``ddx``
    and the external task force ``u_e`` [N].

    Attributes:
        transforms: B_T_0, B_T_1, B_T_2, B_T_E (§1.3), 4x4 in q.
        inverse_kinematics: d_i as functions of the position (x, y, z) (§1.4).
        links: the inertial data read from the URDF.
        com_positions: p_li in the base frame (§2.1), (3, 1) each.
        J_P, J_O: partial linear and angular Jacobians of the link centres of mass, (3, n).
        B_translational, B_rotational: Σ m JᵀJ and Σ J_Oᵀ R I Rᵀ J_O; B their sum (§2.1).
        christoffel: c_ijk, (n, n, n) (§3.1).
        C: Coriolis and centrifugal matrix; g: gravity vector; tau: joint forces [N] (§3.2).
        T, U: kinetic and potential energy [J] (§2).
        J_A, B_A, C_A_xdot, g_A, u: operational-space model of the position task (§5).
        gravity: g0 [m/s²] in the base frame.
    """

    q: sp.ImmutableMatrix
    dq: sp.ImmutableMatrix
    ddq: sp.ImmutableMatrix
    transforms: Mapping[str, sp.ImmutableMatrix]
    inverse_kinematics: Mapping[str, sp.Expr]
    links: tuple[LinkInertia, ...]
    com_positions: tuple[sp.ImmutableMatrix, ...]
    J_P: tuple[sp.ImmutableMatrix, ...]
    J_O: tuple[sp.ImmutableMatrix, ...]
    B_translational: sp.ImmutableMatrix
    B_rotational: sp.ImmutableMatrix
    B: sp.ImmutableMatrix
    christoffel: sp.Array
    C: sp.ImmutableMatrix
    g: sp.ImmutableMatrix
    tau: sp.ImmutableMatrix
    T: sp.Expr
    U: sp.Expr
    x: sp.ImmutableMatrix
    dx: sp.ImmutableMatrix
    ddx: sp.ImmutableMatrix
    u_e: sp.ImmutableMatrix
    J_A: sp.ImmutableMatrix
    B_A: sp.ImmutableMatrix
    C_A_xdot: sp.ImmutableMatrix
    g_A: sp.ImmutableMatrix
    u: sp.ImmutableMatrix
    gravity: sp.ImmutableMatrix


def derive(urdf: str | Path | None = None, gravity: Sequence[float] = GRAVITY) -> SymbolicModel:
    """Derive the PPP's model of report sections 1-5 from the DH table and the URDF.

    Args:
        urdf: URDF file giving the link masses, centres of mass and inertias; ``None`` is the
            packaged ``urdf/ppp.urdf``. Its moving joints must be the DH table's d1, d2, d3.
        gravity: g0, gravity acceleration in the base frame [m/s²] (a direction times 9.81:
            no homogeneous coordinate).

    Returns:
        The :class:`SymbolicModel`; for the packaged URDF B = diag(7.76, 4.88, 2),
        C = 0, g = (0, 47.8728, 0), U = 47.8728 d2 + 27.511164 (report §2-§3).
    """
    table = kinematics.dh_table()
    n = sum(row.joint is not None for row in table)
    q = sp.Matrix(sp.symbols(" ".join(f"d{i + 1}" for i in range(n)), real=True))
    dq = sp.Matrix(sp.symbols(" ".join(f"d{i + 1}_dot" for i in range(n)), real=True))
    ddq = sp.Matrix(sp.symbols(" ".join(f"d{i + 1}_ddot" for i in range(n)), real=True))

    transforms: dict[str, sp.ImmutableMatrix] = {}
    frame_of_joint: dict[int, sp.Matrix] = {}
    current = sp.eye(4)
    for row in table:
        d = _exact(row.d) + (q[row.joint] if row.joint is not None else 0)
        current = current @ _dh_matrix(_angle(row.theta), _angle(row.alpha), _exact(row.a), d)
        current = _tidy(current)
        transforms[f"B_T_{row.name.split('-')[1]}"] = sp.ImmutableMatrix(current)
        if row.joint is not None:
            frame_of_joint[row.joint] = current

    position = sp.Matrix(current[:3, 3])
    task = sp.Matrix(sp.symbols("x y z", real=True))
    solution = sp.solve(list(position - task), list(q), dict=True)
    inverse_kinematics = {str(qi): solution[0][qi] for qi in q} if solution else {}

    links = read_link_inertias(urdf)
    g0 = sp.Matrix([_exact(v) for v in gravity])
    com_positions, J_P, J_O = [], [], []
    B_translational, B_rotational = sp.zeros(n, n), sp.zeros(n, n)
    U = sp.Integer(0)
    for link in links:
        frame = frame_of_joint[link.joint]
        R_i = frame[:3, :3]
        p_l = sp.expand(frame[:3, :3] @ link.com + frame[:3, 3])
        J_p = p_l.jacobian(q)
        # Angular Jacobian from the rotation itself: S(ω) = Ṙ Rᵀ, column j = vee(∂R/∂q_j Rᵀ).
        J_o = sp.Matrix.hstack(*[_tidy(_vee(sp.diff(R_i, qj) @ R_i.T)) for qj in q])
        R_inertia = R_i @ link.rotation
        I_base = R_inertia @ link.inertia @ R_inertia.T
        B_translational += link.mass * J_p.T @ J_p
        B_rotational += _tidy(J_o.T @ I_base @ J_o)
        U += -link.mass * (g0.T @ p_l)[0, 0]
        com_positions.append(sp.ImmutableMatrix(p_l))
        J_P.append(sp.ImmutableMatrix(J_p))
        J_O.append(sp.ImmutableMatrix(J_o))
    B = _tidy(B_translational + B_rotational)
    christoffel = christoffel_symbols(B, list(q))
    C = coriolis_from_christoffel(christoffel, list(dq))
    g = sp.Matrix([sp.expand(sp.diff(U, qi)) for qi in q])
    tau = sp.expand(B @ ddq + C @ dq + g)
    T = sp.expand((dq.T @ B @ dq)[0, 0] / 2)

    x = sp.Matrix(sp.symbols(" ".join(f"x{i + 1}" for i in range(3)), real=True))
    dx = sp.Matrix(sp.symbols(" ".join(f"x{i + 1}_dot" for i in range(3)), real=True))
    ddx = sp.Matrix(sp.symbols(" ".join(f"x{i + 1}_ddot" for i in range(3)), real=True))
    u_e = sp.Matrix(sp.symbols(" ".join(f"u_e{i + 1}" for i in range(3)), real=True))
    J_A = position.jacobian(q)
    J_A_dot = sp.zeros(*J_A.shape)
    for k in range(n):
        J_A_dot += sp.diff(J_A, q[k]) * dq[k]
    B_inv = B.inv()
    B_A = _tidy((J_A @ B_inv @ J_A.T).inv())
    projector = B_A @ J_A @ B_inv
    g_A = _tidy(projector @ g)
    C_A_xdot = projector @ C @ dq - B_A @ J_A_dot @ dq
    if J_A.shape[0] == n:  # square task Jacobian: write C_A ẋ in ẋ through q̇ = J_A⁻¹ ẋ
        C_A_xdot = C_A_xdot.subs(dict(zip(dq, J_A.inv() @ dx)))
    C_A_xdot = _tidy(C_A_xdot)
    u = sp.expand(B_A @ ddx + C_A_xdot + g_A + u_e)

    return SymbolicModel(
        q=sp.ImmutableMatrix(q),
        dq=sp.ImmutableMatrix(dq),
        ddq=sp.ImmutableMatrix(ddq),
        transforms=MappingProxyType(transforms),
        inverse_kinematics=MappingProxyType(inverse_kinematics),
        links=links,
        com_positions=tuple(com_positions),
        J_P=tuple(J_P),
        J_O=tuple(J_O),
        B_translational=sp.ImmutableMatrix(B_translational),
        B_rotational=sp.ImmutableMatrix(B_rotational),
        B=sp.ImmutableMatrix(B),
        christoffel=christoffel,
        C=sp.ImmutableMatrix(C),
        g=sp.ImmutableMatrix(g),
        tau=sp.ImmutableMatrix(tau),
        T=T,
        U=sp.expand(U),
        x=sp.ImmutableMatrix(x),
        dx=sp.ImmutableMatrix(dx),
        ddx=sp.ImmutableMatrix(ddx),
        u_e=sp.ImmutableMatrix(u_e),
        J_A=sp.ImmutableMatrix(J_A),
        B_A=sp.ImmutableMatrix(B_A),
        C_A_xdot=sp.ImmutableMatrix(C_A_xdot),
        g_A=sp.ImmutableMatrix(g_A),
        u=sp.ImmutableMatrix(u),
        gravity=sp.ImmutableMatrix(g0),
    )


#: Above this many operations an expression is printed as it is (no trigonometric
#: combination): a bound on the time the text of a big expression takes.
_COMBINE_OPS = 300

#: A number with at most this many significant digits is printed exactly (what a file or a
#: student writes, 0.3, 27.511164); any other to 6 significant digits.
_EXACT_DIGITS = 9


def _cancelled(expr: sp.Expr) -> sp.Expr:
    """An entry of numerator / det J_A^k with the denominator cancelled where that is cheap
    (fewer than :data:`_COMBINE_OPS` operations): ``trigsimp(cancel(expr))`` when it is
    shorter and keeps the entry's own sines and cosines (no tan, no new angles), e.g.
    2.09788 (cos²q3 − cos⁴q3) / (sin²q3 cos²q3) → 2.09788; else the entry as it is."""
    if sp.count_ops(expr) >= _COMBINE_OPS:
        return expr

    def angles(e: sp.Expr) -> set[sp.Expr]:
        return {f.args[0] for f in e.atoms(sp.sin, sp.cos)}

    cancelled = sp.cancel(expr)
    for candidate in (sp.trigsimp(cancelled), cancelled):
        if (candidate.has(sp.tan, sp.cot, sp.sec, sp.csc) or not angles(candidate) <= angles(expr)
                or sp.count_ops(candidate) >= sp.count_ops(expr)):  # fmt: skip
            continue
        # a number factored out of a sum goes back in (1.2 (sin²q − 1), not 1e-12 (...))
        coeff, rest = candidate.as_coeff_Mul()
        sums = [arg for arg in sp.Mul.make_args(rest) if arg.is_Add]
        if coeff != 1 and sums:
            others = [arg for arg in sp.Mul.make_args(rest) if arg is not sums[0]]
            candidate = sp.Mul(sp.expand(coeff * sums[0]), *others)
        return candidate
    return expr


def _short(value: sp.Number) -> sp.Float:
    """``value`` as printed: its exact decimal when it has at most :data:`_EXACT_DIGITS`
    significant digits, else rounded to 6."""
    number = float(value)
    for digits in range(1, _EXACT_DIGITS + 1):
        text = f"{number:.{digits}g}"
        if (sp.Rational(text) == value) if value.is_Rational else float(text) == number:
            return sp.Float(text, 15)
    return sp.Float(f"{number:.6g}", 15)


def _shortened(expr: sp.Expr) -> sp.Expr:
    """Every non-integer number of ``expr`` by :func:`_short`; exponents, π and surds kept."""
    if expr.is_Number:
        return expr if expr.is_Integer else _short(expr)
    if expr.is_Pow:
        return sp.Pow(_shortened(expr.base), expr.exp)
    if not expr.args or isinstance(expr, sp.NumberSymbol):
        return expr
    if expr.is_Mul and any(isinstance(arg, sp.NumberSymbol) for arg in expr.args):
        return expr.func(*[arg if arg.is_Rational else _shortened(arg) for arg in expr.args])
    return expr.func(*[_shortened(arg) for arg in expr.args])


def readable(expr: Any) -> sp.Expr:
    """``expr`` as a hand derivation writes it: products of sines and cosines of joint angles
    combined into those of sums (cos q1 cos q2 − sin q1 sin q2 → cos(q1 + q2), sympy's fu
    rule TR10i) where the expression is small (< 300 operations), numbers by :func:`_short`.
    The value is unchanged up to that rounding (6 significant digits)."""
    from sympy.simplify.fu import TR10i

    expr = sp.sympify(expr)
    if expr.has(sp.sin, sp.cos) and sp.count_ops(expr) < _COMBINE_OPS:
        expr = TR10i(expr)
    return _shortened(expr)


def to_text(expr: Any, unicode: bool = True) -> str:
    """An expression as the report prints it (:func:`readable`): decimals, no ``*``, ḋ1 and
    d̈1 for rates.

    A matrix becomes one bracketed, column-aligned line per row. ``unicode=False`` keeps
    sympy's plain names (``3.88*d1_dot**2 + ...``), which is what the JSON output uses.
    """
    if isinstance(expr, (sp.MatrixBase, sp.NDimArray)):
        matrix = sp.Matrix(expr)
        cells = [
            [to_text(matrix[i, j], unicode) for j in range(matrix.cols)] for i in range(matrix.rows)
        ]
        widths = [max(len(row[j]) for row in cells) for j in range(matrix.cols)]
        return "\n".join(
            "[ " + "  ".join(text.rjust(width) for text, width in zip(row, widths)) + " ]"
            for row in cells
        )
    import re

    text = sp.sstr(readable(expr), full_prec=False)
    text = re.sub(r"(?<![\d.])(\d+)\.0(?![\d])", r"\1", text)  # 2.0*d3_ddot -> 2*d3_ddot
    return unicode_text(text) if unicode else text


def unicode_text(text: str) -> str:
    """The plain text of :func:`to_text` (``unicode=False``: what the JSON holds) as the
    report prints it: ḋ1, d̈1 for rates, superscript powers, no ``*``."""
    import re
    import unicodedata

    def rate(match: re.Match[str]) -> str:
        letter, index, kind = match.group(1), match.group(2), match.group(3)
        mark = "\u0308" if kind == "ddot" else "\u0307"
        return f"{letter}{mark}{index}"

    text = re.sub(r"\b([a-z])(\d)_(ddot|dot)\b", rate, text)
    superscripts = str.maketrans("0123456789", "⁰¹²³⁴⁵⁶⁷⁸⁹")
    text = re.sub(r"\*\*(\d+)", lambda m: m.group(1).translate(superscripts), text)
    text = text.replace("*", " ")
    return unicodedata.normalize("NFC", text)  # d + combining dot -> ḋ (U+1E0B)


# --- any serial robot ----------------------------------------------------------------------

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

    Symbols are the URDF's joint names (``q1``), rates ``q1_dot``, accelerations ``q1_ddot``
    [m or rad, /s, /s²]. Fields as :class:`SymbolicModel`; ``transforms`` by the frame keys
    given to :func:`derive_chain`; ``links`` the names of the bodies with mass (a body is a
    joint's moving link with its fixed children merged, as Pinocchio builds it) and
    ``masses`` theirs. ``B_A``, ``C_A_xdot``, ``g_A``, ``u`` are None (with ``notes`` saying
    why) when the position task's Jacobian is not square.

    A derivation under a time budget (``derive_chain(..., budget=s)``) fills the fields
    stage by stage (:data:`CHAIN_STAGES`); the fields of the stages it did not reach are None
    and ``skipped`` names those stages with the reason.
    """

    joint_names: tuple[str, ...]
    q: sp.ImmutableMatrix
    dq: sp.ImmutableMatrix
    ddq: sp.ImmutableMatrix
    transforms: Mapping[str, sp.ImmutableMatrix]
    inverse_kinematics: Mapping[str, sp.Expr]
    J_A: sp.ImmutableMatrix
    gravity: sp.ImmutableMatrix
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
        "kinematics": ("joint_names", "q", "dq", "ddq", "transforms", "inverse_kinematics",
                       "J_A", "gravity"),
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
    rotational inertia about it (merged fixed children included). Then, as for the PPP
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
    if budget is not None and not _can_fork():
        _checked_budget(budget)
        note = (f"the symbolic budget of {budget:g} s is not applied: this platform has "
                f"{NO_FORK}, so it ran unbounded")
        yield lambda: _chain_model(dict(stages), {}, note)
        return
    if budget is None:
        yield lambda: _chain_model(dict(stages), {})
        return
    within = _Within(stages, budget)
    try:
        yield lambda: _chain_model(*within.collect())
    finally:
        within.close()


#: What the note of a derivation that could not be bounded says (:func:`chain_derivation`).
NO_FORK = "no fork() for the bounded derivation's child process"


def _can_fork() -> bool:
    """Whether multiprocessing has the ``fork`` start method the budget's child needs."""
    import multiprocessing

    try:
        multiprocessing.get_context("fork")
    except ValueError:  # Windows, or a platform without fork()
        return False
    return True


def _checked_budget(budget: Any) -> float:
    """``budget`` [s] as a float; raises InvalidArgumentError unless a finite number > 0."""
    from ppp_pin.errors import InvalidArgumentError

    if not isinstance(budget, (int, float)) or not budget > 0 or not np.isfinite(budget):
        raise InvalidArgumentError(f"the symbolic budget must be a number of seconds > 0, "
                                   f"got {budget!r}")  # fmt: skip
    return float(budget)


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


class _Within:
    """The generator ``stages`` run in a forked child for at most ``budget`` seconds.

    The child sends each finished stage through a pipe; :meth:`collect` receives them until
    the deadline, :meth:`close` kills and reaps the child, so no process outlives the
    derivation; the child also dies with its parent (:func:`ppp_pin._signals.init_worker`).
    """

    def __init__(self, stages: Any, budget: float) -> None:
        import multiprocessing
        import os
        import time

        self.budget = _checked_budget(budget)
        context = multiprocessing.get_context("fork")
        self.receive, send = context.Pipe(duplex=False)
        self.child = context.Process(
            target=_stage_child, args=(stages, send, os.getpid()), daemon=True
        )
        self.deadline = time.monotonic() + self.budget
        self.child.start()
        send.close()

    def collect(self) -> tuple[dict[str, Any], dict[str, str]]:
        """The stages received by the deadline and, for the others, why they are missing."""
        import time

        derived: dict[str, Any] = {}
        failure = None
        while True:
            remaining = self.deadline - time.monotonic()
            if remaining <= 0 or not self.receive.poll(remaining):
                break
            try:
                name, values = self.receive.recv()
            except EOFError:
                failure = f"stopped: the derivation process ended (exit {self.child.exitcode})"
                break
            if name == "done":
                break
            if name == "error":
                failure = f"failed: {values}"
                break
            derived[name] = values
        self.close()
        budget = self.budget
        reason = failure or f"skipped: beyond the symbolic time budget of {budget:g} s"
        skipped = {stage: reason for stage in CHAIN_STAGES if stage not in derived}
        if failure is None and skipped:
            first = next(iter(skipped))
            skipped = {
                stage: (f"{reason} (the {first} stage did not finish in time)"
                        if stage == first else f"skipped: after the {first} stage, which did "
                        f"not finish within the symbolic time budget of {budget:g} s")
                for stage in skipped
            }  # fmt: skip
        return derived, skipped

    def close(self) -> None:
        """Kill and reap the child (again: harmless)."""
        if self.child.pid is not None and self.child.exitcode is None:
            self.child.kill()
        self.child.join()
        self.receive.close()


def _stage_child(stages: Any, send: Any, parent: int) -> None:
    """The child of :class:`_Within`: each stage sent as it ends, then ``("done", None)``."""
    from ppp_pin._signals import init_worker

    init_worker(parent)
    try:
        for name, values in stages:
            send.send((name, values))
        send.send(("done", None))
    except Exception as exc:  # reported by the parent as the reason of the missing stages
        send.send(("error", f"{type(exc).__name__}: {exc}"))
    finally:
        send.close()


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
    inverse_kinematics: dict[str, sp.Expr] = {}
    if not any(revolute[1:]):  # affine in q: solve exactly
        task = sp.Matrix(sp.symbols("x y z", real=True))
        solution = sp.solve(list(position - task), list(q), dict=True)
        if len(solution) == 1 and all(qi in solution[0] for qi in q):
            inverse_kinematics = {str(qi): solution[0][qi] for qi in q}
    yield "kinematics", {
        "joint_names": names,
        "q": sp.ImmutableMatrix(q),
        "dq": sp.ImmutableMatrix(dq),
        "ddq": sp.ImmutableMatrix(ddq),
        "transforms": transforms,
        "inverse_kinematics": inverse_kinematics,
        "J_A": sp.ImmutableMatrix(J_A),
        "gravity": sp.ImmutableMatrix(g0),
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
        "B_A": sp.ImmutableMatrix(over(B_A_numerator, 2).applyfunc(_cancelled)),
        "g_A": sp.ImmutableMatrix(over(g_A_numerator, 1).applyfunc(_cancelled)),
        "notes": ["operational space in q (x = p_E(q) has no closed-form inverse in general)"],
    }
    J_A_dot = sp.zeros(3, n)
    for k in range(n):
        J_A_dot += sp.diff(J_A, q[k]) * dq[k]
    dx = sp.Matrix(sp.symbols("x1_dot x2_dot x3_dot", real=True))
    ddx = sp.Matrix(sp.symbols("x1_ddot x2_ddot x3_ddot", real=True))
    u_e = sp.Matrix(sp.symbols("u_e1 u_e2 u_e3", real=True))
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
