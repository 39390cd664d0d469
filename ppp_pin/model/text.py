"""The data of :func:`ppp_pin.model.info.model_sections` as text, in the report's order and
notation: what ``ppp-pin model`` prints, for every robot."""

from __future__ import annotations

import json
from collections.abc import Sequence
from typing import Any

from ppp_pin.model.tables import angle_text

__all__ = ["joint_limits_text", "render_text"]

#: How the text of a part that is not given starts (the rest says why).
_NOTES = ("skipped", "not given", "failed", "stopped", "symbolic operational space skipped")

#: A symbolic matrix longer than this (characters of its JSON) is left to ``--json``.
_LONGEST = 1200


def _cell(value: Any) -> str:
    if isinstance(value, str):  # an expression of model_sections: already readable
        from ppp_pin.model.notation import unicode_text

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


def _block(label: str, value: Any, json_key: str = "") -> list[str]:
    """A matrix, a vector or a note (a string: a skipped symbolic part) as text lines; a
    symbolic matrix longer than :data:`_LONGEST` is named, not printed."""
    if isinstance(value, str):
        return [f"  {label}: {value}"]
    if value is None:
        return [f"  {label}: -"]
    size = len(json.dumps(value))
    if json_key and size > _LONGEST:
        return [f"  {label}: {size} characters of expressions, in --json ({json_key})"]
    return _matrix_lines(label, value)


def _blocks(*pairs: tuple[str, Any, str]) -> list[str]:
    """Several :func:`_block` separated by blank lines."""
    lines: list[str] = []
    for label, value, key in pairs:
        lines += [*_block(label, value, key), ""]
    return lines[:-1]


def _entries(value: Any) -> list[Any]:
    """Every entry of nested lists."""
    return [e for item in value for e in _entries(item)] if isinstance(value, list) else [value]


def _expression(value: str) -> str:
    """An expression as the report prints it, or the note of a skipped derivation as is."""
    return value if value.startswith(_NOTES) else _cell(value)


def _bound(value: float | None, infinite: str) -> str:
    return infinite if value is None else f"{value:g}"


def _dh_lines(sections: dict[str, Any]) -> list[str]:
    dh = sections["dh_table"]
    if dh["source"] == "urdf":
        lines = _heading("1.2", "Joint table of the URDF (no DH table: not from a robot card)")
        for row in dh["rows"]:
            lines.append(
                f"  {row['joint']:24s} {row['type']:10s} {row['parent']} -> {row['child']}: "
                f"xyz ({row['xyz']}) rpy ({row['rpy']})"
                + (f" axis ({row['axis']})" if row["axis"] else "")
            )
    else:
        lines = _heading("1.2", "DH table (standard convention, m and rad)")
        theta = max(8, *(len(row["theta_text"]) + 2 for row in dh["rows"]))
        alpha = max(8, *(len(row["alpha_text"]) + 2 for row in dh["rows"]))
        a = max(5, *(len(_cell(row["a"])) + 2 for row in dh["rows"]))
        lines.append(f"  {'':5}{'theta':>{theta}}{'alpha':>{alpha}}{'a':>{a}}  d")
        for row in dh["rows"]:
            lines.append(
                f"  {row['frames']:5}{row['theta_text']:>{theta}}{row['alpha_text']:>{alpha}}"
                f"{_cell(row['a']):>{a}}  {row['d_text']}"
            )
    return [*lines, f"  {joint_limits_text(sections)}"]


def _kinematics_lines(sections: dict[str, Any]) -> list[str]:
    robot = sections["robot"]
    kin = sections["direct_kinematics"]
    lines = _heading("1.3", "Direct kinematics (frames in the base frame)")
    if isinstance(kin["symbolic"], str):
        lines.append(f"  symbolic: {kin['symbolic']}")
        matrices = kin["at_q0_pinocchio"]
    else:
        matrices = kin["symbolic"]
    lines += _blocks(*((key, matrix, "") for key, matrix in matrices.items()))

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
    for name, branch in ik["ee_zyz"].items():
        angles = ", ".join(angle_text(a) for a in branch["angles"])
        lines.append(f"  ZYZ ({name.replace('_', ' ')}, branch {branch['branch']:+d}): ({angles}),"
                     f" rebuilds R_E to {branch['rebuild_error']:.1e}")  # fmt: skip
    lines.append(f"  ({ik['note']})")

    diff = sections["differential_kinematics"]
    lines += _heading("1.5", "Differential kinematics at q (J_A = T_A(phi)^-1 J, ZYZ angles)")
    return lines + _blocks(
        ("J_P (symbolic)", diff["position_jacobian"], "differential_kinematics.position_jacobian"),
        ("J", diff["geometric_jacobian_at_q0"], ""),
        ("J_A", diff["analytical_jacobian_at_q0"], ""),
    )


def _energy_lines(sections: dict[str, Any]) -> list[str]:
    kinetic = sections["kinetic_energy"]
    lines = _heading("2.1", "Kinetic energy")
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
    for key, label in (("com_positions", "p_l"), ("partial_jacobians", "J_P")):
        values = kinetic[key]
        if isinstance(values, str):
            lines.append(f"  {label}: {values}")
            continue
        lines += _blocks(*((f"{label}{i}", value, f"kinetic_energy.{key}")
                           for i, value in enumerate(values, start=1)))  # fmt: skip
        lines.append("")
    J_O = kinetic["angular_jacobians"]
    if not isinstance(J_O, str) and not any(_entries(J_O)):
        lines.append("  J_O = 0 for every body (no joint rotates), so the rotational inertias "
                     "add nothing to B:")  # fmt: skip
    lines += _blocks(("B_rot", kinetic["B_rotational"], "kinetic_energy.B_rotational"),
                     ("B", kinetic["B"], "kinetic_energy.B"))  # fmt: skip
    lines.append(f"  T = {_expression(kinetic['T'])}")

    potential = sections["potential_energy"]
    lines += _heading("2.2", "Potential energy")
    lines.append(f"  g0 = {potential['g0']} m/s^2 (a direction: no homogeneous 1)")
    at_q = potential["U_at_q0"]
    at_q = f"   (at q: {at_q:g} J)" if isinstance(at_q, float) else ""
    lines.append(f"  U = {_expression(potential['U'])}{at_q}")
    return lines


def _dynamics_lines(sections: dict[str, Any]) -> list[str]:
    lagrangian = sections["lagrangian"]
    lines = _heading("3.2", "Lagrangian formulation")
    lines += _blocks(*((key, lagrangian[key], f"lagrangian.{key}") for key in ("B", "C")))
    count = lagrangian["christoffel_nonzero"]
    lines.append("" if count is None else f"  (non-zero Christoffel symbols: {count})")
    lines += _blocks(*((key, lagrangian[key], f"lagrangian.{key}") for key in ("g", "tau")))

    rne = sections["rne"]
    lines += _heading("4.2", "RNE formulation (Pinocchio RNEA) at q, dq")
    lines += _blocks(*((label, rne[key], "") for key, label in (
        ("B", "B"), ("C_dq", "C dq"), ("g", "g"), ("n", "n = C dq + g"), ("tau", "tau"))))

    ops = sections["operational_space"]
    lines += _heading("5.2", "Operational space dynamic model (position task)")
    lines.append("  B_A(x) x'' + C_A(x, x') x' + g_A(x) = u - u_e")
    lines += _blocks(*((label, ops[key], f"operational_space.{key}") for key, label in (
        ("B_A", "B_A"), ("C_A_xdot", "C_A x'"), ("g_A", "g_A"), ("u", "u"))))
    lines.append("")
    numbers = ops["pinocchio_at_q0"]
    if isinstance(numbers, str):
        lines.append(f"  at q: {numbers}")
    else:
        lines += _blocks(("B_A(q)", numbers["B_A"], ""), ("g_A(q)", numbers["g_A"], ""),
                         ("C_A xdot(q, dq)", numbers["C_A_xdot"], ""),
                         ("J_A' dq", numbers["J_A_dot_dq"], ""))  # fmt: skip
    lines.append(f"  ({ops['note']})")
    return lines


def render_text(sections: dict[str, Any]) -> str:
    """The data of :func:`ppp_pin.model.info.model_sections` as text, in the report's order
    and notation."""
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
    lines += _dh_lines(sections)
    lines += _kinematics_lines(sections)
    lines += _energy_lines(sections)
    lines += _dynamics_lines(sections)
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
