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

from collections.abc import Sequence
from typing import Any

import numpy as np

from ppp_pin import dynamics, kinematics
from ppp_pin.robot import Robot, load_robot

__all__ = ["model_sections", "render_text"]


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


def _angle_text(value: float) -> str:
    ratio = value / (np.pi / 2)
    if abs(ratio - round(ratio)) < 1e-12:
        k = round(ratio)
        return {0: "0", 1: "pi/2", -1: "-pi/2", 2: "pi", -2: "-pi"}.get(k, f"{k}*pi/2")
    return f"{value:.6g}"


def _tau_text(B: np.ndarray, C_dq: np.ndarray, g: np.ndarray) -> list[str]:
    """τ_i = Σ_j B_ij d̈_j + (C q̇)_i + g_i as text, from numbers (report §4.2)."""
    import sympy as sp

    from ppp_pin.symbolic import to_text

    ddq = sp.symbols(" ".join(f"d{i + 1}_ddot" for i in range(len(g))), real=True)
    out = []
    for i in range(len(g)):
        expr = sum(sp.Rational(repr(_number(B[i, j]))) * ddq[j] for j in range(len(g)))
        expr += sp.Rational(repr(_number(C_dq[i] + g[i])))
        out.append(to_text(expr, unicode=False))
    return out


def model_sections(robot: Robot | None = None) -> dict[str, Any]:
    """Every result of report sections 1-5 as JSON-serialisable data.

    Args:
        robot: the PPP (the packaged ``urdf/ppp.urdf`` when ``None``), or a copy of its URDF
            with other inertial data; it must carry the report's DH frames.

    Returns:
        A dict with one entry per report section: ``dh_table`` (1.2), ``direct_kinematics``
        (1.3), ``inverse_kinematics`` (1.4), ``differential_kinematics`` (1.5),
        ``kinetic_energy`` (2.1), ``potential_energy`` (2.2), ``lagrangian`` (3.2), ``rne``
        (4.2), ``operational_space`` (5.2), plus ``robot``. Matrices are nested lists; an entry
        is a float where it is a number and a sympy string (``"d1 + 0.2"``,
        ``"7.76*d1_ddot"``) where it depends on the state.
    """
    from ppp_pin import symbolic

    robot = load_robot() if robot is None else robot
    model = symbolic.derive(robot.urdf)
    q0 = np.zeros(robot.nq)
    zero = np.zeros(robot.nv)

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

    rne = dynamics.rne_model(robot, q0, zero)
    operational = dynamics.operational_space(robot, q0, zero)
    gravity = np.array(robot.model.gravity.linear, dtype=float)

    return {
        "robot": {
            "name": robot.name,
            "urdf": str(robot.urdf),
            "ee_frame": robot.ee_frame,
            "joints": robot.joint_names,
            "gravity": _numeric(gravity),
        },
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
            "source": "Pinocchio RNEA at q = 0: g = tau(q,0,0), C dq = tau(q,dq,0) - g, "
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
    if isinstance(value, str):
        from ppp_pin.symbolic import to_text

        return to_text(value)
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
    lines += _heading("1.5", "Differential kinematics at q = 0 (J_A = T_A(phi)^-1 J, ZYZ angles)")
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
