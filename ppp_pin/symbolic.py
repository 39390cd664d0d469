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

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from fractions import Fraction
from pathlib import Path
from types import MappingProxyType
from typing import Any

import numpy as np
import sympy as sp

from ppp_pin import kinematics
from ppp_pin.errors import URDFError

__all__ = [
    "LinkInertia",
    "SymbolicModel",
    "christoffel_symbols",
    "coriolis_from_christoffel",
    "derive",
    "read_link_inertias",
    "to_text",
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
    ct, st, ca, sa = sp.cos(theta), sp.sin(theta), sp.cos(alpha), sp.sin(alpha)
    return sp.Matrix(
        [
            [ct, -st * ca, st * sa, a * ct],
            [st, ct * ca, -ct * sa, a * st],
            [0, sa, ca, d],
            [0, 0, 0, 1],
        ]
    )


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

    from ppp_pin.robot import _check_urdf_file, urdf_path

    path = urdf_path("ppp") if urdf is None else Path(urdf).expanduser().resolve()
    _check_urdf_file(path)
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


def to_text(expr: Any, unicode: bool = True) -> str:
    """An expression as the report prints it: decimals, no ``*``, ḋ1 and d̈1 for rates.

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
    import unicodedata

    text = sp.sstr(sp.N(sp.sympify(expr), 15), full_prec=False)
    text = re.sub(r"(?<![\d.])(\d+)\.0(?![\d])", r"\1", text)  # 2.0*d3_ddot -> 2*d3_ddot
    if not unicode:
        return text

    def rate(match: re.Match[str]) -> str:
        letter, index, kind = match.group(1), match.group(2), match.group(3)
        mark = "\u0308" if kind == "ddot" else "\u0307"
        return f"{letter}{mark}{index}"

    text = re.sub(r"\b([a-z])(\d)_(ddot|dot)\b", rate, text)
    text = text.replace("**2", "²").replace("*", " ")
    return unicodedata.normalize("NFC", text)  # d + combining dot -> ḋ (U+1E0B)
