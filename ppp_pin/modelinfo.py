"""Report sections 1-5 as data, and as text laid out the way the report presents them.

:func:`model_sections` gathers the DH table, the direct and inverse kinematics, the Jacobians,
the energies and the joint- and operational-space dynamics of the PPP: symbolic results from
:mod:`ppp_pin.symbolic` (the Lagrangian derivation) beside numeric results from Pinocchio
(frames, Jacobians, RNEA, the operational-space formulas). Everything it returns is plain
JSON data (floats, strings, lists, dicts). :func:`render_text` prints it.

``ppp-pin model`` is ``print(render_text(model_sections()))``; ``ppp-pin model --json`` is
``json.dumps(model_sections(), indent=2)``.
"""

from __future__ import annotations

import contextlib
from collections.abc import Sequence
from typing import Any

import numpy as np

from ppp_pin import _validate, dynamics, kinematics
from ppp_pin.errors import URDFError
from ppp_pin.robot import Robot, configuration, load_robot
from ppp_pin.robot.cards import Card

__all__ = ["DEFAULT_SYMBOLIC_BUDGET", "default_configuration", "default_q", "model_sections",
           "render_text"]  # fmt: skip

#: Default wall-clock limit [s] of the symbolic derivation of ``ppp-pin model`` (and of the
#: report page's model sections) for a robot other than the report's PPP.
DEFAULT_SYMBOLIC_BUDGET = 8.0


def default_q(robot: Robot) -> np.ndarray:
    """Where ``ppp-pin model`` evaluates the numbers: per joint 0 if it is strictly inside the
    joint's range, else the middle of the range (continuous joints: 0), (nv,)."""
    lower, upper = robot.q_lower, robot.q_upper
    values = np.zeros(robot.nv)
    for joint in robot.model.joints[1:]:
        if joint.nq != joint.nv:
            continue
        for k in range(joint.nq):
            low, high = lower[joint.idx_q + k], upper[joint.idx_q + k]
            if np.isfinite(low) and np.isfinite(high) and not low < 0.0 < high:
                values[joint.idx_v + k] = (low + high) / 2.0
    return values


#: Rank tolerance of the position Jacobian (as :func:`_operational_numbers` uses it).
_RANK_TOL = 1e-9


def _position_rank(robot: Robot, q: np.ndarray) -> tuple[int, float]:
    """Rank and smallest singular value of the position Jacobian J_P(q) (3, nv)."""
    J = kinematics.geometric_jacobian(robot, configuration(robot, q))[:3]
    sigma = np.linalg.svd(J, compute_uv=False)
    return int(np.sum(sigma > _RANK_TOL)), float(sigma[-1])


def default_configuration(robot: Robot) -> tuple[np.ndarray, str]:
    """Where ``ppp-pin model`` evaluates the numbers, and why there, ((nv,), text).

    :func:`default_q` if the position Jacobian has full rank min(3, nv) there (so that B_A
    exists when nv = 3); else the first of default_q + k δ, k = 1 ... 8, with full rank, where
    δ is 0.3 rad on a revolute joint and a tenth of the range (0.05 m without one) on a
    prismatic joint, kept inside the range.
    """
    base = default_q(robot)
    full = min(3, robot.nv)
    rank, sigma = _position_rank(robot, base)
    if rank == full:
        return base, "default: 0 where 0 is inside a joint's range, else its middle"
    lower, upper = _limits(robot)
    revolute = np.array([np.linalg.norm(row[3:]) > 0.5 for row in
                         kinematics.geometric_jacobian(robot, configuration(robot, base)).T])
    span = np.where(np.isfinite(upper - lower), upper - lower, np.inf)
    step = np.where(revolute, 0.3, np.where(np.isfinite(span), span / 10.0, 0.05))
    margin = np.where(np.isfinite(span), span / 100.0, 0.0)
    for k in range(1, 9):
        candidate = np.clip(base + k * step, lower + margin, upper - margin)
        if _position_rank(robot, candidate)[0] == full:
            return candidate, (
                f"default {_q_text(base)} is singular (position Jacobian rank {rank} < {full}, "
                f"sigma_min = {sigma:.3g}): moved every joint by {k} x (0.3 rad, or a tenth of "
                "a prismatic joint's range) to the first configuration of full rank"
            )
    return base, (
        f"default: 0 where 0 is inside a joint's range, else its middle (singular there: "
        f"position Jacobian rank {rank} < {full}, and no nearby configuration has full rank)"
    )


def _q_text(q: Any) -> str:
    """``0`` for the zero configuration (as the report writes it), else ``(0.1, 0, 0.05)``."""
    values = [float(v) for v in q]
    if not any(values):
        return "0"
    return "(" + ", ".join(f"{v:g}" for v in values) + ")"


def _is_report_ppp(robot: Robot) -> bool:
    """The report's PPP (or a copy with other inertias): its DH frames and joints d1, d2, d3."""
    frames = kinematics.PPP_DH_FRAMES.values()
    prismatic = all(j.shortname().startswith("JointModelP") for j in robot.model.joints[1:])
    return (
        robot.joint_names == ["d1", "d2", "d3"]
        and prismatic
        and all(robot.model.existFrame(frame) for frame in frames)
        and robot.ee_frame == "ee"
    )


def takes_symbolic_budget(robot: Robot) -> bool:
    """Whether :func:`model_sections`' ``symbolic_budget`` bounds ``robot``'s derivation:
    every robot but the report's PPP, whose model is the report's closed-form derivation
    (:func:`ppp_pin.symbolic.derive`, not staged, not bounded)."""
    return not _is_report_ppp(robot)


def _number(value: float) -> float:
    """A float for JSON with round-off (1e-17, -0.0) removed."""
    return round(float(value), 12) + 0.0


def _numeric(array: Any) -> Any:
    """A numpy array as nested lists of clean floats."""
    array = np.asarray(array, dtype=float)
    if array.ndim == 0:
        return _number(array)
    return [_numeric(row) for row in array]


def _symbolic(matrix: Any) -> Any:
    """A sympy matrix or expression as nested lists: a float where the entry is a number."""
    import sympy as sp

    from ppp_pin.symbolic import to_text

    if isinstance(matrix, sp.MatrixBase):
        rows = [[_symbolic(matrix[i, j]) for j in range(matrix.cols)] for i in range(matrix.rows)]
        return [row[0] for row in rows] if matrix.cols == 1 else rows
    expr = sp.sympify(matrix)
    if not expr.free_symbols:
        return _number(float(expr))
    return to_text(expr, unicode=False)


#: The symbolic fields whose exact expressions the JSON keeps beside the printed ones.
_FULL_PRECISION = ("transforms", "J_A", "B", "C", "g", "T", "U", "B_A", "g_A")


def _full_precision(model: Any) -> dict[str, Any]:
    """The exact expressions (rationals: every digit) of the derived symbolic fields, as
    sympy strings, nested as the printed ones: the JSON's ``full_precision``."""
    import sympy as sp

    def exact(value: Any) -> Any:
        if isinstance(value, sp.MatrixBase):
            rows = [[sp.sstr(value[i, j]) for j in range(value.cols)] for i in range(value.rows)]
            return [row[0] for row in rows] if value.cols == 1 else rows
        return sp.sstr(value)

    out: dict[str, Any] = {}
    for field in _FULL_PRECISION:
        value = getattr(model, field, None)
        if value is None:
            continue
        out[field] = {k: exact(v) for k, v in value.items()} if field == "transforms" else (
            exact(value))  # fmt: skip
    return out


def _angle_text(value: float) -> str:
    ratio = value / (np.pi / 2)
    if abs(ratio - round(ratio)) < 1e-12:
        k = round(ratio)
        return {0: "0", 1: "pi/2", -1: "-pi/2", 2: "pi", -2: "-pi"}.get(k, f"{k}*pi/2")
    return f"{value:.6g}"


def _tau_text(
    B: np.ndarray, C_dq: np.ndarray, g: np.ndarray, names: Sequence[str] | None = None
) -> list[str]:
    """τ_i = Σ_j B_ij d̈_j + (C q̇)_i + g_i as text, from numbers (report §4.2)."""
    import sympy as sp

    from ppp_pin.symbolic import to_text

    names = [f"d{i + 1}" for i in range(len(g))] if names is None else list(names)
    ddq = [sp.Symbol(f"{name}_ddot", real=True) for name in names]
    out = []
    for i in range(len(g)):
        expr = sum(sp.Rational(repr(_number(B[i, j]))) * ddq[j] for j in range(len(g)))
        expr += sp.Rational(repr(_number(C_dq[i] + g[i])))
        out.append(to_text(expr, unicode=False))
    return out


def model_sections(
    robot: Robot | None = None,
    *,
    q: Any = None,
    card: Card | None = None,
    dq: Any = None,
    symbolic_budget: float | None = DEFAULT_SYMBOLIC_BUDGET,
    chain_sink: list[Any] | None = None,
) -> dict[str, Any]:
    """Every result of report sections 1-5 as JSON-serialisable data, for any serial robot.

    Args:
        robot: the PPP (the packaged ``urdf/ppp.urdf`` when ``None``) or a copy of its URDF
            with other inertial data (the report's derivation from Table 1); or any serial
            robot (:func:`ppp_pin.robots.resolve_robot`), derived from its URDF chain.
        q: joint values [m or rad] (nv,) at which every numeric quantity is evaluated
            (default :func:`default_configuration`: 0 where 0 is inside a joint's range, else
            the middle, moved off a singularity of the position Jacobian); the keys keep their
            report names (``at_q0``...), top-level ``q`` says where (``q_choice`` why).
        dq: joint rates [m/s or rad/s] (nv,) of C q̇, τ and C_A ẋ (default 0); top-level
            ``dq``.
        symbolic_budget: wall-clock limit [s] of the symbolic derivation of a robot other than
            the report's PPP (None: no limit); the parts not derived in time are strings
            saying so, and ``robot["symbolic_skipped"]`` names them.
        card: the robot card the robot came from: its DH table is section 1.2 (otherwise
            the URDF's joint table is).
        chain_sink: a list that receives the :class:`~ppp_pin.symbolic.ChainModel` these
            sections were derived from (None when not derived), for a caller that checks it
            (the report's verification) without deriving it again; a robot other than the PPP.

    Returns:
        A dict with one entry per report section: ``dh_table`` (1.2), ``direct_kinematics``
        (1.3), ``inverse_kinematics`` (1.4), ``differential_kinematics`` (1.5),
        ``kinetic_energy`` (2.1), ``potential_energy`` (2.2), ``lagrangian`` (3.2), ``rne``
        (4.2), ``operational_space`` (5.2), plus ``robot`` and ``q``. Matrices are nested
        lists; an entry is a float where it is a number and a sympy string (``"d1 + 0.2"``,
        ``"7.76*d1_ddot"``) where it depends on the state, written as a hand derivation
        (:func:`ppp_pin.symbolic.readable`: cos(q1 + q2), 6 significant digits unless the
        number is short); ``full_precision`` holds the exact expressions beside them. Above
        :data:`~ppp_pin.symbolic.MAX_SYMBOLIC_JOINTS` moving joints each symbolic entry is a
        string saying why it is skipped.

    Raises:
        DimensionError, NonFiniteError: ``q`` or ``dq`` is not nv finite numbers.
    """
    robot = load_robot() if robot is None else robot
    if q is None:
        values, choice = default_configuration(robot)
    else:
        values, choice = _validate.vector("q", q, robot.nv), "given"
    rates = np.zeros(robot.nv) if dq is None else _validate.vector("dq", dq, robot.nv)
    if not _is_report_ppp(robot):
        return _any_robot_sections(robot, values, card, rates, choice, symbolic_budget,
                                   chain_sink)
    from ppp_pin import symbolic

    model = symbolic.derive(robot.urdf)
    q0 = values

    table = kinematics.dh_table()
    dh_rows = [
        {
            "frames": row.name,
            "theta": float(row.theta),
            "theta_text": _angle_text(row.theta),
            "alpha": float(row.alpha),
            "alpha_text": _angle_text(row.alpha),
            "a": _number(row.a),
            "d": _number(row.d),
            "d_text": row.d_text,
            "joint": None if row.joint is None else f"d{row.joint + 1}",
        }
        for row in table
    ]
    limits = {
        name: [_number(low), _number(high)]
        for name, low, high in zip(robot.joint_names, robot.q_lower, robot.q_upper)
    }

    frames_at_zero = kinematics.frame_transforms(robot, q0)
    T_base_ee = kinematics.forward(robot, q0)
    R_E = T_base_ee[:3, :3]
    branches = {}
    for branch in (1, -1):
        angles = kinematics.euler_zyz(R_E, branch=branch)
        rebuild_error = np.abs(kinematics.rotation_zyz(angles) - R_E).max()
        branches["theta_positive" if branch == 1 else "theta_negative"] = {
            "branch": branch,
            "angles": _numeric(angles),
            "angles_over_pi": _numeric(angles / np.pi),
            "rebuild_error": float(rebuild_error),
        }

    rne = dynamics.rne_model(robot, q0, rates)
    operational = dynamics.operational_space(robot, q0, rates)
    gravity = np.array(robot.model.gravity.linear, dtype=float)

    return {
        "robot": {
            "name": robot.name,
            "urdf": str(robot.urdf),
            "ee_frame": robot.ee_frame,
            "joints": robot.joint_names,
            "joint_units": robot.joint_units,
            "gravity": _numeric(gravity),
        },
        "q": _numeric(q0),
        "q_choice": choice,
        "dq": _numeric(rates),
        "full_precision": _full_precision(model),
        "dh_table": {
            "section": "1.2",
            "convention": "standard DH, A = Rz(theta) Tz(d) Tx(a) Rx(alpha); angles rad, m",
            "rows": dh_rows,
            "joint_limits": limits,
        },
        "direct_kinematics": {
            "section": "1.3",
            "symbolic": {key: _symbolic(value) for key, value in model.transforms.items()},
            "at_q0_pinocchio": {key: _numeric(value) for key, value in frames_at_zero.items()},
        },
        "inverse_kinematics": {
            "section": "1.4",
            "closed_form": {
                key: symbolic.to_text(value, unicode=False)
                for key, value in model.inverse_kinematics.items()
            },
            "ee_position_at_q0": _numeric(T_base_ee[:3, 3]),
            "ee_rotation": _numeric(R_E),
            "ee_zyz": branches,
            "note": (
                "the orientation is constant, R_E for every q; euler_zyz returns the "
                "theta_positive branch, the report prints the theta_negative one"
            ),
        },
        "differential_kinematics": {
            "section": "1.5",
            "euler_angles": "ZYZ",
            "position_jacobian": _symbolic(model.J_A),
            "geometric_jacobian_at_q0": _numeric(kinematics.geometric_jacobian(robot, q0)),
            "analytical_jacobian_at_q0": _numeric(kinematics.analytical_jacobian(robot, q0)),
        },
        "kinetic_energy": {
            "section": "2.1",
            "links": [link.link for link in model.links],
            "masses": [_number(float(link.mass)) for link in model.links],
            "com_positions": [_symbolic(p) for p in model.com_positions],
            "partial_jacobians": [_symbolic(J) for J in model.J_P],
            "angular_jacobians": [_symbolic(J) for J in model.J_O],
            "B_rotational": _symbolic(model.B_rotational),
            "B": _symbolic(model.B),
            "T": symbolic.to_text(model.T, unicode=False),
        },
        "potential_energy": {
            "section": "2.2",
            "g0": _symbolic(model.gravity),
            "U": symbolic.to_text(model.U, unicode=False),
        },
        "lagrangian": {
            "section": "3.2",
            "B": _symbolic(model.B),
            "C": _symbolic(model.C),
            "g": _symbolic(model.g),
            "tau": _symbolic(model.tau),
            "christoffel_nonzero": sum(
                1 for c in np.array(model.christoffel.tolist(), dtype=object).flat if c != 0
            ),
        },
        "rne": {
            "section": "4.2",
            "source": f"Pinocchio RNEA at q = {_q_text(q0)}"
            + (f", dq = {_q_text(rates)}" if rates.any() else "") + ": g = tau(q,0,0), "
            "C dq = tau(q,dq,0) - g, "
            "B e_i = tau(q,0,e_i) - g",
            "B": _numeric(rne.B),
            "C_dq": _numeric(rne.C_dq),
            "g": _numeric(rne.g),
            "tau": _tau_text(rne.B, rne.C_dq, rne.g),
        },
        "operational_space": {
            "section": "5.2",
            "task": "position x = (x1, x2, x3) of the end effector, base frame",
            "J_A": _symbolic(model.J_A),
            "B_A": _symbolic(model.B_A),
            "C_A_xdot": _symbolic(model.C_A_xdot),
            "g_A": _symbolic(model.g_A),
            "u": _symbolic(model.u),
            "pinocchio_at_q0": {
                "B_A": _numeric(operational.B_A),
                "C_A_xdot": _numeric(operational.C_A_xdot),
                "g_A": _numeric(operational.g_A),
            },
            "note": (
                "the orientation rows of the report's 6-vector u are u_e4..u_e6 alone: "
                "the PPP cannot rotate"
            ),
        },
    }


# --- text ---------------------------------------------------------------------------------


def _cell(value: Any) -> str:
    if isinstance(value, str):  # an expression of model_sections: already readable
        from ppp_pin.symbolic import unicode_text

        return unicode_text(value)
    if isinstance(value, (int, float)):
        text = f"{value:.6g}"
        return "0" if text == "-0" else text
    return str(value)


def _matrix_lines(label: str, matrix: Sequence[Any]) -> list[str]:
    """``label = [ ... ]`` with one bracketed row per line, columns aligned."""
    rows = [list(row) if isinstance(row, list) else [row] for row in matrix]
    cells = [[_cell(value) for value in row] for row in rows]
    widths = [max(len(row[j]) for row in cells) for j in range(len(cells[0]))]
    prefix = f"  {label} = "
    lines = []
    for index, row in enumerate(cells):
        body = "  ".join(text.rjust(width) for text, width in zip(row, widths))
        lead = prefix if index == (len(cells) - 1) // 2 else " " * len(prefix)
        lines.append(f"{lead}[ {body} ]")
    return lines


def _heading(number: str, title: str) -> list[str]:
    text = f"{number} {title}"
    return ["", text, "-" * len(text)]


def render_text(sections: dict[str, Any]) -> str:
    """The data of :func:`model_sections` as text, in the report's order and notation."""
    if "symbolic" in sections["robot"]:
        return _render_any(sections)
    lines = [
        f"Model of {sections['robot']['name']!r} (report sections 1-5)",
        f"URDF {sections['robot']['urdf']}, gravity g0 = {sections['robot']['gravity']} m/s^2",
    ]

    dh = sections["dh_table"]
    lines += _heading("1.2", "DH table (standard convention, m and rad)")
    header = f"  {'':5}{'theta':>8}{'alpha':>8}{'a':>5}  d"
    lines.append(header)
    for row in dh["rows"]:
        lines.append(
            f"  {row['frames']:5}{row['theta_text']:>8}{row['alpha_text']:>8}"
            f"{_cell(row['a']):>5}  {row['d_text']}"
        )
    lines.append(
        "  joint limits [m]: "
        + ", ".join(
            f"{name} in [{low:g}, {high:g}]" for name, (low, high) in dh["joint_limits"].items()
        )
    )

    lines += _heading("1.3", "Direct kinematics (frames in the base frame)")
    for key, matrix in sections["direct_kinematics"]["symbolic"].items():
        lines += _matrix_lines(key, matrix)
        lines.append("")
    lines.pop()

    ik = sections["inverse_kinematics"]
    lines += _heading("1.4", "Inverse kinematics (closed form)")
    for key, value in ik["closed_form"].items():
        lines.append(f"  {key} = {value}")
    lines += _matrix_lines("R_E", ik["ee_rotation"])
    for name, branch in ik["ee_zyz"].items():
        angles = ", ".join(_angle_text(a) for a in branch["angles"])
        lines.append(
            f"  ZYZ ({name.replace('_', ' ')}, branch {branch['branch']:+d}): ({angles}),"
            f" rebuilds R_E to {branch['rebuild_error']:.1e}"
        )
    lines.append(f"  ({ik['note']})")

    diff = sections["differential_kinematics"]
    at = _q_text(sections.get("q", [0.0]))
    title = f"Differential kinematics at q = {at} (J_A = T_A(phi)^-1 J, ZYZ angles)"
    lines += _heading("1.5", title)
    lines += _matrix_lines("J", diff["geometric_jacobian_at_q0"])
    lines.append("")
    lines += _matrix_lines("J_A", diff["analytical_jacobian_at_q0"])

    kin = sections["kinetic_energy"]
    lines += _heading("2.1", "Kinetic energy")
    lines.append(
        "  masses [kg]: "
        + ", ".join(f"m{i + 1} = {m:g}" for i, m in enumerate(kin["masses"]))
        + f"  (links {', '.join(kin['links'])} of the URDF)"
    )
    for index, position in enumerate(kin["com_positions"]):
        lines += [*_matrix_lines(f"p_l{index + 1}", position), ""]
    for index, jacobian in enumerate(kin["partial_jacobians"]):
        lines += [*_matrix_lines(f"J_P{index + 1}", jacobian), ""]
    lines.append("  J_O1 = J_O2 = J_O3 = 0, so the rotational inertias add nothing to B:")
    lines += _matrix_lines("B_rot", kin["B_rotational"])
    lines.append("")
    lines += _matrix_lines("B", kin["B"])
    lines.append(f"  T = {_cell(kin['T'])}")

    pot = sections["potential_energy"]
    lines += _heading("2.2", "Potential energy")
    lines.append(f"  g0 = {pot['g0']} m/s^2 (a direction: no homogeneous 1)")
    lines.append(f"  U = {_cell(pot['U'])}")

    lag = sections["lagrangian"]
    lines += _heading("3.2", "Lagrangian formulation")
    lines += _matrix_lines("B", lag["B"])
    lines.append("")
    lines += _matrix_lines("C", lag["C"])
    lines.append(f"  (non-zero Christoffel symbols: {lag['christoffel_nonzero']})")
    lines += _matrix_lines("g", lag["g"])
    lines.append("")
    lines += _matrix_lines("tau", lag["tau"])

    rne = sections["rne"]
    lines += _heading("4.2", "RNE formulation (Pinocchio RNEA)")
    lines += _matrix_lines("B", rne["B"])
    lines.append("")
    lines += _matrix_lines("C dq", rne["C_dq"])
    lines.append("")
    lines += _matrix_lines("g", rne["g"])
    lines.append("")
    lines += _matrix_lines("tau", rne["tau"])

    ops = sections["operational_space"]
    lines += _heading("5.2", "Operational space dynamic model (position task)")
    lines.append("  B_A(x) x'' + C_A(x, x') x' + g_A(x) = u - u_e")
    lines += _matrix_lines("B_A", ops["B_A"])
    lines.append("")
    lines += _matrix_lines("C_A x'", ops["C_A_xdot"])
    lines.append("")
    lines += _matrix_lines("g_A", ops["g_A"])
    lines.append("")
    lines += _matrix_lines("u", ops["u"])
    lines.append(f"  ({ops['note']})")
    return "\n".join(lines)


# --- any serial robot ---------------------------------------------------------------------


def _card_rows(card: Card) -> list[dict[str, Any]]:
    """The card's DH table, rows as the PPP's (``frames``, θ, α, a, d and their texts)."""

    def row(frames: str, theta: float, alpha: float, a: float, d: float, joint: str | None,
            kind: str | None) -> dict[str, Any]:  # fmt: skip
        theta_text, d_text = _angle_text(theta), f"{d:g}"
        if kind == "revolute":
            theta_text = joint if theta == 0 else f"{joint} + {_angle_text(theta)}"
        elif kind == "prismatic":
            d_text = joint if d == 0 else f"{joint} {'+' if d >= 0 else '-'} {abs(d):g}"
        return {
            "frames": frames,
            "theta": float(theta),
            "theta_text": theta_text,
            "alpha": float(alpha),
            "alpha_text": _angle_text(alpha),
            "a": _number(a),
            "d": _number(d),
            "d_text": d_text,
            "joint": joint,
            "type": kind or "fixed",
        }

    rows = []
    if card.base.dh is not None:
        rows.append(row("B-0", *card.base.dh, None, None))
    n = len(card.joints)
    for index, joint in enumerate(card.joints):
        rows.append(row(f"{index}-{index + 1}", joint.theta, joint.alpha, joint.a, joint.d,
                        joint.name, joint.type))  # fmt: skip
    if card.ee.dh is not None:
        rows.append(row(f"{n}-E", *card.ee.dh, None, None))
    return rows


def _urdf_rows(robot: Robot) -> list[dict[str, Any]]:
    """The URDF's joint table: each joint's type, parent and child, origin and axis."""
    import xml.etree.ElementTree as ET

    rows = []
    for joint in ET.parse(robot.urdf).getroot().findall("joint"):
        origin = joint.find("origin")
        axis = joint.find("axis")
        rows.append(
            {
                "joint": joint.get("name"),
                "type": "locked" if joint.get("name") in robot.locked_joints else joint.get("type"),
                "parent": joint.find("parent").get("link"),  # type: ignore[union-attr]
                "child": joint.find("child").get("link"),  # type: ignore[union-attr]
                "xyz": origin.get("xyz", "0 0 0") if origin is not None else "0 0 0",
                "rpy": origin.get("rpy", "0 0 0") if origin is not None else "0 0 0",
                "axis": axis.get("xyz", "1 0 0") if axis is not None else "",
            }
        )
    return rows


def _frame_keys(robot: Robot, card: Card | None) -> dict[str, str]:
    """Output key to frame: B_T_0 ... B_T_n, B_T_E for a card's DH frames; for a URDF the
    body frame of each moving joint (B_T_<link>) and the end effector (B_T_E)."""
    model = robot.model
    if card is not None and all(model.existFrame(j.link.name) for j in card.joints):
        keys = {"B_T_0": card.base.name}
        keys.update({f"B_T_{i + 1}": j.link.name for i, j in enumerate(card.joints)})
        keys["B_T_E"] = robot.ee_frame
        return {key: frame for key, frame in keys.items() if model.existFrame(frame)}
    keys = {}
    for j in range(1, model.njoints):
        body = _body_frame(robot, j)
        if body is not None:
            keys[f"B_T_{body}"] = body
    keys["B_T_E"] = robot.ee_frame
    return keys


def _urdf_masses(robot: Robot) -> dict[str, float]:
    """Each URDF link's ``<inertial><mass>`` [kg] as the file gives it (links with mass)."""
    import xml.etree.ElementTree as ET

    massive = {}
    for link in ET.parse(robot.urdf).getroot().findall("link"):
        mass = link.find("inertial/mass")
        if mass is not None and float(mass.get("value", "0")) > 0.0:
            massive[link.get("name")] = float(mass.get("value"))
    return massive


def _body_links(robot: Robot, joint_id: int) -> list[str]:
    """The URDF links (BODY frames) of joint ``joint_id``'s body: its moving link and those
    fixed to it, which Pinocchio merges into one body."""
    import pinocchio as pin

    return [
        frame.name
        for frame in robot.model.frames
        if frame.parentJoint == joint_id and frame.type == pin.FrameType.BODY
    ]


def _body_frame(robot: Robot, joint_id: int) -> str | None:
    """The URDF link (BODY frame) carried by joint ``joint_id``: the first with mass in the
    URDF (a card's DH frame rather than its massless pivot), else the first; None if none."""
    bodies = _body_links(robot, joint_id)
    massive = _urdf_masses(robot)
    return next((name for name in bodies if name in massive), bodies[0] if bodies else None)


def _operational_numbers(
    robot: Robot, q: np.ndarray, dq: np.ndarray
) -> tuple[Any, str | None]:
    """B_A, C_A ẋ, g_A at (q, q̇), or the reason the position task has no model there."""
    J = kinematics.geometric_jacobian(robot, q)[:3]
    sigma = np.linalg.svd(J, compute_uv=False)
    rank = int(np.sum(sigma > _RANK_TOL))
    if rank < 3:
        where = "a singular configuration: give another --q" if robot.nv >= 3 else (
            f"the robot has {robot.nv} joint(s) for a 3-coordinate task"
        )
        return None, (
            f"B_A = (J_A B^-1 J_A^T)^-1 does not exist: the position Jacobian has rank "
            f"{rank} < 3 at this q, sigma_min = {sigma[-1]:.3g} ({where})"
        )
    operational = dynamics.operational_space(robot, q, dq)
    numbers = {
        "B_A": _numeric(operational.B_A),
        "C_A_xdot": _numeric(operational.C_A_xdot),
        "g_A": _numeric(operational.g_A),
        "J_A_dot_dq": _numeric(dynamics.task_jacobian_dot_times_dq(robot, q, dq)),
    }
    return numbers, None


def dynamics_reason(robot: Robot, card: Card | None = None) -> str | None:
    """Why the dynamics of ``robot`` (loaded with ``kinematics_only=True``) are undefined, as
    :func:`ppp_pin.robot.load_robot` says it (a moving joint that moves no mass), or None;
    for a robot from ``card``, named by the card's keys (:func:`ppp_pin.cards.missing_masses`).
    """
    from ppp_pin.robot import check_dynamics
    from ppp_pin.robot.cards import missing_masses

    reason = None if card is None else missing_masses(card)
    if reason is not None:
        return f"not given: {reason}"

    try:
        check_dynamics(robot)
    except URDFError as exc:
        return f"not given: {exc}"
    return None


def _inertias(robot: Robot) -> list[dict[str, Any]]:
    """The body of each moving joint: mass [kg], centre of mass [m] and inertia about it
    [kg m²], in its link frame (a card's DH frame Σ_i), read back from the model.

    A body is the joint's URDF link with every link fixed to it merged in (Pinocchio's
    fixed-joint merge: the Panda's hand and locked fingers belong to ``panda_link7``'s body).
    ``urdf_links`` lists the URDF links with mass in the body and the mass the file gives
    each; ``link`` is the one link's name, or the merged links' names joined by ``+``.
    """
    import pinocchio as pin

    masses = _urdf_masses(robot)
    bodies = []
    for j in range(1, robot.model.njoints):
        body = robot.model.inertias[j]
        if body.mass <= 0.0:
            continue
        name = _body_frame(robot, j)
        placement = pin.SE3.Identity() if name is None else robot.model.frames[
            robot.model.getFrameId(name)].placement  # fmt: skip
        R, p = placement.rotation, placement.translation
        merged = [link for link in _body_links(robot, j) if link in masses]
        bodies.append({
            "link": "+".join(merged) if len(merged) > 1 else name or robot.model.names[j],
            "joint": robot.model.names[j],
            "urdf_links": [{"link": link, "mass": _number(masses[link])} for link in merged],
            "mass": _number(body.mass),
            "com": _numeric(R.T @ (body.lever - p)),
            "inertia": _numeric(R.T @ body.inertia @ R),
            "frame": f"link frame {name}" if name else f"joint frame {robot.model.names[j]}",
        })  # fmt: skip
    return bodies


def _any_robot_numbers(
    robot: Robot, q: np.ndarray, rates: np.ndarray, no_dynamics: str | None
) -> tuple[Any, ...]:
    """The numeric parts of :func:`_any_robot_sections`: ZYZ branches, IK target and
    solutions, J_A, RNE and operational-space numbers at (q, q̇), (branches, R_E, target,
    solutions, prismatic, analytical, rne, operational, operational_reason)."""
    from ppp_pin import ik

    T_base_ee = kinematics.forward(robot, q)
    R_E = T_base_ee[:3, :3]
    branches = {}
    for branch in (1, -1):
        try:
            angles = kinematics.euler_zyz(R_E, branch=branch)
        except ValueError as exc:  # the ZYZ representation singularity, sin θ = 0
            branches["theta_positive" if branch == 1 else "theta_negative"] = {"error": str(exc)}
            continue
        branches["theta_positive" if branch == 1 else "theta_negative"] = {
            "branch": branch,
            "angles": _numeric(angles),
            "angles_over_pi": _numeric(angles / np.pi),
            "rebuild_error": float(np.abs(kinematics.rotation_zyz(angles) - R_E).max()),
        }
    target = T_base_ee[:3, 3]
    solutions = ik.inverse_all(robot, target)
    prismatic = ik.is_all_prismatic(robot)
    try:
        analytical = _numeric(kinematics.analytical_jacobian(robot, q))
    except ValueError as exc:
        analytical = f"not defined at this q: {exc}"
    if no_dynamics:
        rne = operational = None
        operational_reason = no_dynamics
    else:
        rne = dynamics.rne_model(robot, q, rates)
        operational, operational_reason = _operational_numbers(robot, q, rates)
    return (branches, R_E, target, solutions, prismatic, analytical, rne, operational,
            operational_reason)


def _any_robot_sections(
    robot: Robot,
    values: np.ndarray,
    card: Card | None,
    rates: np.ndarray,
    choice: str,
    budget: float | None,
    chain_sink: list[Any] | None = None,
) -> dict[str, Any]:
    """:func:`model_sections` of a robot other than the report's PPP."""
    from ppp_pin import symbolic

    q = configuration(robot, values)
    frames = _frame_keys(robot, card)
    skip = unsupported = symbolic.symbolic_skip_reason(robot.model)
    no_dynamics = dynamics_reason(robot, card)
    with contextlib.ExitStack() as stack:
        # the symbolic derivation runs (in a child process, within its budget) while the
        # numeric sections are computed here
        result = None if skip else stack.enter_context(
            symbolic.chain_derivation(robot, frames, budget=budget))  # fmt: skip
        numbers = _any_robot_numbers(robot, q, rates, no_dynamics)
        chain = None
        if result is not None:
            try:
                chain = result()
            except URDFError as exc:  # not even the kinematics within the budget
                skip = str(exc)
    if chain_sink is not None:
        chain_sink.append(chain)
    (branches, R_E, target, solutions, prismatic, analytical, rne, operational,
     operational_reason) = numbers  # fmt: skip

    def sym(field: str, dynamic: bool = True) -> Any:
        """A symbolic field as data, or the reason it is missing."""
        if dynamic and no_dynamics:
            return no_dynamics
        if chain is None:
            return skip
        value = getattr(chain, field)
        if value is None:
            return chain.missing(field) or chain.notes[-1]
        if isinstance(value, tuple):
            return [_symbolic(item) for item in value]
        if field in ("T", "U"):
            return symbolic.to_text(value, unicode=False)
        return _symbolic(value)

    def numeric(value: Any) -> Any:
        return no_dynamics if no_dynamics else value

    inertias = _inertias(robot)
    if card is not None:
        dh = {
            "section": "1.2",
            "convention": "standard DH, A = Rz(theta) Tz(d) Tx(a) Rx(alpha); angles rad, m; "
            "the joint variable adds to theta (revolute) or to d (prismatic)",
            "source": f"robot card {card.source}" if card.source else "robot card",
            "rows": _card_rows(card),
        }
    else:
        dh = {
            "section": "1.2",
            "convention": "URDF joint table (no DH table: the robot did not come from a card): "
            "origin xyz [m] / rpy [rad] from the parent link, axis in the child frame",
            "source": "urdf",
            "rows": _urdf_rows(robot),
        }
    dh["joint_limits"] = {
        name: [_number(low) if np.isfinite(low) else None,
               _number(high) if np.isfinite(high) else None]
        for name, low, high in zip(robot.joint_names, *_limits(robot))
    }  # fmt: skip
    if chain is not None:
        skipped = dict(chain.skipped)
    else:
        skipped = {stage: str(skip) for stage in symbolic.CHAIN_STAGES}
    if unsupported:
        symbolic_line = unsupported
    else:
        unbounded = next((n for n in chain.notes if symbolic.NO_FORK in n), None) if (
            chain is not None) else None  # fmt: skip
        symbolic_line = "derived with sympy from the URDF chain" + (
            f"; {unbounded}" if unbounded else f" within {budget:g} s" if budget is not None
            else ""
        )  # fmt: skip
        if skipped:
            parts = "; ".join(f"{symbolic.STAGE_TITLES[stage]}" for stage in skipped)
            symbolic_line += f"; not derived: {parts} ({next(iter(skipped.values()))}; "
            symbolic_line += "raise --symbolic-budget to derive them)"
    return {
        "robot": {
            "name": robot.name,
            "urdf": str(robot.urdf),
            "ee_frame": robot.ee_frame,
            "joints": robot.joint_names,
            "joint_units": robot.joint_units,
            "gravity": _numeric(robot.model.gravity.linear),
            "card": None if card is None or card.source is None else str(card.source),
            "symbolic": symbolic_line,
            "symbolic_budget": budget,
            "symbolic_skipped": skipped,
            "dynamics": no_dynamics or "given (every moving joint moves mass)",
            "effort_limits": [
                None if not np.isfinite(e) else _number(e) for e in robot.effort_limit
            ],
        },
        "q": _numeric(values),
        "q_choice": choice,
        "dq": _numeric(rates),
        "full_precision": {} if chain is None or no_dynamics else _full_precision(chain),
        "dh_table": dh,
        "direct_kinematics": {
            "section": "1.3",
            "symbolic": skip if chain is None else {
                key: _symbolic(value) for key, value in chain.transforms.items()
            },
            "at_q0_pinocchio": {
                key: _numeric(kinematics.forward(robot, q, frame)) for key, frame in frames.items()
            },
        },
        "inverse_kinematics": {
            "section": "1.4",
            "closed_form": {}
            if chain is None
            else {
                key: symbolic.to_text(value, unicode=False)
                for key, value in chain.inverse_kinematics.items()
            },
            "method": "closed form (all joints prismatic: p is affine in q)"
            if prismatic
            else "multi-start damped Gauss-Newton in the joint box (ppp_pin.ik.inverse_all)",
            "target": _numeric(target),
            "solutions": [_numeric(solution) for solution in solutions],
            "ee_position_at_q0": _numeric(target),
            "ee_rotation": _numeric(R_E),
            "ee_zyz": branches,
            "note": "every distinct solution inside the joint box of the position target "
            "p_E(q); for more than 3 joints they are a sample of a continuum",
        },
        "differential_kinematics": {
            "section": "1.5",
            "euler_angles": "ZYZ",
            "position_jacobian": sym("J_A", dynamic=False),
            "geometric_jacobian_at_q0": _numeric(kinematics.geometric_jacobian(robot, q)),
            "analytical_jacobian_at_q0": analytical,
        },
        "kinetic_energy": {
            "section": "2.1",
            "links": [body["link"] for body in inertias],
            "masses": [body["mass"] for body in inertias],
            "inertias": inertias,
            "com_positions": sym("com_positions"),
            "partial_jacobians": sym("J_P"),
            "angular_jacobians": sym("J_O"),
            "B_rotational": sym("B_rotational"),
            "B": sym("B"),
            "T": sym("T"),
            "T_at_q0": numeric("T = 1/2 dq^T B(q) dq: B at q in section 4.2"),
        },
        "potential_energy": {
            "section": "2.2",
            "g0": _numeric(robot.model.gravity.linear),
            "U": sym("U"),
            "U_at_q0": numeric(_number(dynamics.potential_energy(robot, q))),
        },
        "lagrangian": {
            "section": "3.2",
            "B": sym("B"),
            "C": sym("C"),
            "g": sym("g"),
            "tau": sym("tau"),
            "christoffel_nonzero": None if chain is None or chain.christoffel is None
            or no_dynamics else sum(
                1 for c in np.array(chain.christoffel.tolist(), dtype=object).flat if c != 0
            ),
        },
        "rne": {
            "section": "4.2",
            "source": "Pinocchio RNEA at q (top-level 'q') and dq (top-level 'dq'): "
            "g = tau(q,0,0), C dq = tau(q,dq,0) - g, B e_i = tau(q,0,e_i) - g",
            "B": numeric(rne and _numeric(rne.B)),
            "C_dq": numeric(rne and _numeric(rne.C_dq)),
            "g": numeric(rne and _numeric(rne.g)),
            "n": numeric(rne and _numeric(rne.C_dq + rne.g)),
            "tau": numeric(rne and _tau_text(rne.B, rne.C_dq, rne.g, robot.joint_names)),
        },
        "operational_space": {
            "section": "5.2",
            "task": "position x = (x1, x2, x3) of the end effector, base frame",
            "J_A": sym("J_A", dynamic=False),
            "B_A": sym("B_A"),
            "C_A_xdot": sym("C_A_xdot"),
            "g_A": sym("g_A"),
            "u": sym("u"),
            "pinocchio_at_q0": operational if operational is not None else operational_reason,
            "note": "symbolic B_A, C_A xdot, g_A in q (x = p_E(q)); numbers at q and dq",
        },
    }


def _limits(robot: Robot) -> tuple[np.ndarray, np.ndarray]:
    """Joint limits per velocity coordinate (continuous joints: -inf, inf)."""
    lower, upper = np.full(robot.nv, -np.inf), np.full(robot.nv, np.inf)
    for joint in robot.model.joints[1:]:
        if joint.nq == joint.nv:
            v = slice(joint.idx_v, joint.idx_v + joint.nv)
            q = slice(joint.idx_q, joint.idx_q + joint.nq)
            lower[v], upper[v] = robot.q_lower[q], robot.q_upper[q]
    return lower, upper


def _block(label: str, value: Any) -> list[str]:
    """A matrix, a vector or a note (a string: a skipped symbolic part) as text lines."""
    if isinstance(value, str):
        return [f"  {label}: {value}"]
    if value is None:
        return [f"  {label}: -"]
    return _matrix_lines(label, value)


#: How the text of a part that is not given starts (the rest says why).
_NOTES = ("skipped", "not given", "failed", "stopped", "symbolic operational space skipped")


def _expression(value: str) -> str:
    """An expression as the report prints it, or the note of a skipped derivation as is."""
    return value if value.startswith(_NOTES) else _cell(value)


def _bound(value: float | None, infinite: str) -> str:
    return infinite if value is None else f"{value:g}"


def _render_any(sections: dict[str, Any]) -> str:
    """:func:`render_text` of a robot other than the PPP."""
    robot = sections["robot"]
    q_text = ", ".join(f"{n} = {v:g}" for n, v in zip(robot["joints"], sections["q"]))
    lines = [
        f"Model of {robot['name']!r} (report sections 1-5)",
        f"URDF {robot['urdf']}" + (f", card {robot['card']}" if robot["card"] else ""),
        f"end effector {robot['ee_frame']!r}, gravity g0 = {robot['gravity']} m/s^2",
        f"numbers at q: {q_text} ({sections['q_choice']}), "
        + "dq = " + ", ".join(f"{v:g}" for v in sections["dq"]),
        f"dynamics: {robot['dynamics']}",
        f"symbolic: {robot['symbolic']}",
    ]
    dh = sections["dh_table"]
    if dh["source"] == "urdf":
        lines += _heading("1.2", "Joint table of the URDF (no DH table: not from a robot card)")
        for row in dh["rows"]:
            lines.append(
                f"  {row['joint']:24s} {row['type']:10s} {row['parent']} -> {row['child']}: "
                f"xyz ({row['xyz']}) rpy ({row['rpy']})"
                + (f" axis ({row['axis']})" if row["axis"] else "")
            )
    else:
        lines += _heading("1.2", "DH table (standard convention, m and rad)")
        lines.append(f"  {'':5}{'theta':>14}{'alpha':>10}{'a':>8}  d")
        for row in dh["rows"]:
            lines.append(
                f"  {row['frames']:5}{row['theta_text']:>14}{row['alpha_text']:>10}"
                f"{_cell(row['a']):>8}  {row['d_text']}"
            )
    lines.append(f"  {joint_limits_text(sections)}")

    kin = sections["direct_kinematics"]
    lines += _heading("1.3", "Direct kinematics (frames in the base frame)")
    if isinstance(kin["symbolic"], str):
        lines.append(f"  symbolic: {kin['symbolic']}")
        matrices = kin["at_q0_pinocchio"]
    else:
        matrices = kin["symbolic"]
    for key, matrix in matrices.items():
        lines += [*_matrix_lines(key, matrix), ""]
    lines.pop()

    ik = sections["inverse_kinematics"]
    lines += _heading("1.4", "Inverse kinematics of the end-effector position")
    for key, value in ik["closed_form"].items():
        lines.append(f"  {key} = {value}")
    lines.append(f"  method: {ik['method']}")
    count = len(ik["solutions"])
    lines.append(f"  target p_E(q) = {ik['target']}: {count} solution(s) in the box")
    for solution in ik["solutions"]:
        pairs = zip(robot["joints"], solution)
        lines.append("    " + ", ".join(f"{n} = {v:.6g}" for n, v in pairs))
    lines += _matrix_lines("R_E", ik["ee_rotation"])

    diff = sections["differential_kinematics"]
    lines += _heading("1.5", "Differential kinematics at q")
    lines += _block("J_P (symbolic)", diff["position_jacobian"])
    lines.append("")
    lines += _block("J", diff["geometric_jacobian_at_q0"])
    lines.append("")
    lines += _block("J_A", diff["analytical_jacobian_at_q0"])

    kinetic = sections["kinetic_energy"]
    lines += _heading("2.1", "Kinetic energy")
    lines.append(
        "  masses [kg]: "
        + (", ".join(f"{link} {m:g}" for link, m in zip(kinetic["links"], kinetic["masses"]))
           or "none")
    )  # fmt: skip
    for body in kinetic["inertias"]:
        com = ", ".join(_cell(v) for v in body["com"])
        merged = body["urdf_links"]
        if len(merged) > 1:  # one body of the model, several links of the URDF
            parts = " + ".join(f"{part['link']} {part['mass']:g} kg" for part in merged)
            lines.append(f"  body of joint {body['joint']} = URDF links {parts} (merged: "
                         "fixed joints between them):")  # fmt: skip
        lines.append(f"  {body['link']}: m = {body['mass']:g} kg, centre of mass ({com}) m, "
                     f"inertia about it [kg m^2] in the {body['frame']}:")  # fmt: skip
        lines += _matrix_lines("I", body["inertia"])
    lines += _block("B", kinetic["B"])
    lines.append(f"  T = {_expression(kinetic['T'])}")

    potential = sections["potential_energy"]
    lines += _heading("2.2", "Potential energy")
    lines.append(f"  g0 = {potential['g0']} m/s^2")
    at_q = potential["U_at_q0"]
    at_q = f"   (at q: {at_q:g} J)" if isinstance(at_q, float) else ""
    lines.append(f"  U = {_expression(potential['U'])}{at_q}")

    lagrangian = sections["lagrangian"]
    lines += _heading("3.2", "Lagrangian formulation")
    for key in ("B", "C", "g", "tau"):
        lines += [*_block(key, lagrangian[key]), ""]
    lines.pop()

    rne = sections["rne"]
    lines += _heading("4.2", "RNE formulation (Pinocchio RNEA) at q, dq")
    for key, label in (("B", "B"), ("C_dq", "C dq"), ("g", "g"), ("n", "n = C dq + g"),
                       ("tau", "tau")):  # fmt: skip
        lines += [*_block(label, rne[key]), ""]
    lines.pop()

    ops = sections["operational_space"]
    lines += _heading("5.2", "Operational space dynamic model (position task)")
    lines.append("  B_A(x) x'' + C_A(x, x') x' + g_A(x) = u - u_e")
    for key, label in (("B_A", "B_A"), ("g_A", "g_A")):
        lines += [*_block(label, ops[key]), ""]
    numbers = ops["pinocchio_at_q0"]
    if isinstance(numbers, str):
        lines.append(f"  at q: {numbers}")
    else:
        lines += [*_block("B_A(q)", numbers["B_A"]), "", *_block("g_A(q)", numbers["g_A"]),
                  "", *_block("C_A xdot(q, dq)", numbers["C_A_xdot"]),
                  "", *_block("J_A' dq", numbers["J_A_dot_dq"])]
    return "\n".join(lines)


def joint_limits_text(sections: dict[str, Any]) -> str:
    """``joint limits [UNIT]: NAME in [low, high], ...`` of :func:`model_sections`, in each
    joint's own unit (m or rad, from the robot's joint types: ``robot.joint_units``), one unit
    per joint where they differ; a joint without limits reads "continuous"."""
    units = sections["robot"]["joint_units"]
    uniform = len(set(units)) == 1
    parts = []
    for (name, (low, high)), unit in zip(sections["dh_table"]["joint_limits"].items(), units):
        if low is None and high is None:
            parts.append(f"{name} continuous (no limits)")
            continue
        bounds = f"[{_bound(low, 'no lower limit')}, {_bound(high, 'no upper limit')}]"
        parts.append(f"{name} in {bounds}" + ("" if uniform else f" {unit}"))
    return ("joint limits" + (f" [{units[0]}]" if uniform else "") + ": " + ", ".join(parts))
