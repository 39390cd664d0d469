"""Sections 1-5 of the report page: the model (:mod:`ppp_pin.model`) as HTML."""

from __future__ import annotations

from typing import Any

from ppp_pin.report.html import (
    esc,
    fmt,
    format_list,
    math_line,
    math_matrix,
    table,
)


def model_html(sections: dict[str, Any]) -> str:
    from ppp_pin import modelinfo

    if not isinstance(sections["direct_kinematics"]["symbolic"], dict):
        # symbolic parts skipped (more than 4 joints): the text of `ppp-pin model`
        return (
            '<section id="model"><h2>Sections 1-5: the model</h2><pre>'
            f"{esc(modelinfo.render_text(sections))}</pre></section>"
        )
    dh = sections["dh_table"]
    parts = ['<section id="model"><h2>Sections 1-5: the model</h2>']
    parts.append('<h3 id="s1-2">1.2 DH table</h3>')
    if dh["rows"] and "frames" not in dh["rows"][0]:  # a URDF without a card: its joint table
        parts.append(
            table(list(dh["rows"][0]), ([esc(fmt(v)) for v in r.values()] for r in dh["rows"]))
        )
    else:
        parts.append(
            table(
                ["frames", "θ", "α", "a [m]", "d [m]"],
                (
                    [
                        esc(r["frames"]),
                        esc(r["theta_text"]),
                        esc(r["alpha_text"]),
                        esc(fmt(r["a"])),
                        esc(r["d_text"]),
                    ]
                    for r in dh["rows"]
                ),
            )
        )
    limits = modelinfo.joint_limits_text(sections)
    parts.append(f"<p>{esc(limits[0].upper() + limits[1:])}</p>")
    parts.append('<h3 id="s1-3">1.3 Direct kinematics</h3>')
    for key, matrix in sections["direct_kinematics"]["symbolic"].items():
        parts.append(math_matrix(key, matrix))
    ik = sections["inverse_kinematics"]
    parts.append('<h3 id="s1-4">1.4 Inverse kinematics</h3>')
    for key, expression in ik["closed_form"].items():
        parts.append(math_line(key, expression))
    parts.append(math_matrix("R_E", ik["ee_rotation"]))
    for label, branch in ik["ee_zyz"].items():
        angles = ", ".join(f"{a:.6g}π" for a in branch["angles_over_pi"])
        parts.append(
            f"<p>ZYZ angles ({esc(label)}): ({esc(angles)}), rebuild error "
            f"{branch['rebuild_error']:.1e}</p>"
        )
    parts.append(  # every solution, as `ppp-pin model` lists them
        f"<p>Position target p_E(q) = {esc(format_list(ik['target']))}: "
        f"{len(ik['solutions'])} solution(s) in the joint box ({esc(ik['method'])})</p>"
    )
    rows = ([esc(fmt(v)) for v in s] for s in ik["solutions"])
    parts.append(table(sections["robot"]["joints"], rows))
    parts.append(f"<p>{esc(ik['note'])}</p>")
    dk = sections["differential_kinematics"]
    q = sections["q"]
    at = "q = 0" if not any(q) else "q = " + format_list(q)
    parts.append('<h3 id="s1-5">1.5 Differential kinematics</h3>')
    if any(q):
        parts.append(f"<p>Numbers at {esc(at)} ({esc(sections['q_choice'])}).</p>")
    parts.append(math_matrix(f"J ({at})", dk["geometric_jacobian_at_q0"]))
    parts.append(math_matrix(f"J_A ({at})", dk["analytical_jacobian_at_q0"]))
    ke = sections["kinetic_energy"]
    parts.append('<h3 id="s2-1">2.1 Kinetic energy</h3>')
    parts.append(f"<p>Link masses [kg]: {esc(', '.join(fmt(m) for m in ke['masses']))}</p>")
    if isinstance(ke["com_positions"], str):  # not derived: the reason
        parts.append(math_matrix("p_l", ke["com_positions"]))
    else:
        for i, (p, J) in enumerate(zip(ke["com_positions"], ke["partial_jacobians"]), start=1):
            parts.append(math_matrix(f"p_l{i}", p) + math_matrix(f"J_P{i}", J))
    parts.append(math_matrix("B", ke["B"]))
    parts.append(math_line("T", ke["T"]))
    parts.append('<h3 id="s2-2">2.2 Potential energy</h3>')
    parts.append(math_line("U", sections["potential_energy"]["U"]))
    lag = sections["lagrangian"]
    parts.append('<h3 id="s3-2">3.2 Lagrangian formulation</h3>')
    for key in ("B", "C", "g", "tau"):
        parts.append(math_matrix("τ" if key == "tau" else key, lag[key]))
    rne = sections["rne"]
    parts.append('<h3 id="s4-2">4.2 RNE formulation</h3>')
    parts.append(f"<p>{esc(rne['source'])}</p>")
    parts.append(
        math_matrix("B", rne["B"])
        + math_matrix("C q̇", rne["C_dq"])
        + math_matrix("g", rne["g"])
        + math_matrix("τ", rne["tau"])
    )
    op = sections["operational_space"]
    parts.append('<h3 id="s5-2">5.2 Operational-space model</h3>')
    parts.append(f"<p>{esc(op['task'])}</p>")
    for key in ("J_A", "B_A", "C_A_xdot", "g_A", "u"):
        parts.append(math_matrix({"C_A_xdot": "C_A ẋ"}.get(key, key), op[key]))
    numbers = op.get("pinocchio_at_q0")
    if isinstance(numbers, dict):
        parts.append(f"<p>At {esc(at)}:</p>" + "".join(
            math_matrix(f"{label}", numbers[key])
            for key, label in (("B_A", "B_A(q)"), ("g_A", "g_A(q)"), ("C_A_xdot", "C_A ẋ"))
        ))  # fmt: skip
    elif numbers is not None:
        parts.append(f"<p>At {esc(at)}: {esc(numbers)}</p>")
    parts.append(f"<p>{esc(op['note'])}</p></section>")
    return "\n".join(parts)
