"""Report sections 1-5 of any serial robot as data (:func:`model_sections`).

The DH table, the direct and inverse kinematics, the Jacobians, the energies and the joint-
and operational-space dynamics: symbolic results of the one sympy derivation
(:func:`ppp_pin.model.symbolic.derive_chain`, the report's PPP included) beside numeric
results from Pinocchio (frames, Jacobians, RNEA, the operational-space formulas). Everything
it returns is plain JSON data (floats, strings, lists, dicts);
:func:`ppp_pin.model.text.render_text` prints it.

``ppp-pin model`` is ``print(render_text(model_sections(robot, card=card)))``; ``ppp-pin model
--json`` is ``json.dumps(model_sections(robot, card=card), indent=2)``.
"""

from __future__ import annotations

import contextlib
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ppp_pin import _validate, dynamics, kinematics
from ppp_pin.errors import URDFError
from ppp_pin.model.tables import (
    card_rows,
    dynamics_reason,
    frame_keys,
    inertias,
    limits,
    number,  # fmt: skip
    numeric,
    urdf_rows,
)
from ppp_pin.robot import Robot, configuration, data_dir
from ppp_pin.robot.cards import Card

__all__ = ["DEFAULT_SYMBOLIC_BUDGET", "REPORT_NOTES", "default_configuration", "default_q",
           "dynamics_reason", "model_sections"]  # fmt: skip

#: Default wall-clock limit [s] of the symbolic derivation of ``ppp-pin model`` (and of the
#: report page's model sections).
DEFAULT_SYMBOLIC_BUDGET = 8.0

#: What the report writes beside the sections of its own robot, by the robot card its Table 1
#: comes from (a card file of the package's data folder): section key to the remark (its
#: errata, docs/errata.md). Another robot's card has none.
REPORT_NOTES: Mapping[str, Mapping[str, str]] = {
    "ppp.toml": {
        "inverse_kinematics": "euler_zyz returns the theta_positive branch, the report prints "
        "the theta_negative one",
        "operational_space": "the orientation rows of the report's 6-vector u are u_e4..u_e6 "
        "alone: the PPP cannot rotate",
    }
}


def _report_notes(card: Card | None) -> Mapping[str, str]:
    """The :data:`REPORT_NOTES` of ``card`` (none unless it is a card of the data folder)."""
    if card is None or card.source is None:
        return {}
    source = Path(card.source).resolve()
    if source.parent != data_dir().resolve():
        return {}
    return REPORT_NOTES.get(source.name, {})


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
    lower, upper = limits(robot)
    revolute = np.array([np.linalg.norm(row[3:]) > 0.5 for row in
                         kinematics.geometric_jacobian(robot, configuration(robot, base)).T])
    span = np.where(np.isfinite(upper - lower), upper - lower, np.inf)
    step = np.where(revolute, 0.3, np.where(np.isfinite(span), span / 10.0, 0.05))
    margin = np.where(np.isfinite(span), span / 100.0, 0.0)
    for k in range(1, 9):
        candidate = np.clip(base + k * step, lower + margin, upper - margin)
        if _position_rank(robot, candidate)[0] == full:
            return candidate, (
                f"default {q_text(base)} is singular (position Jacobian rank {rank} < {full}, "
                f"sigma_min = {sigma:.3g}): moved every joint by {k} x (0.3 rad, or a tenth of "
                "a prismatic joint's range) to the first configuration of full rank"
            )
    return base, (
        f"default: 0 where 0 is inside a joint's range, else its middle (singular there: "
        f"position Jacobian rank {rank} < {full}, and no nearby configuration has full rank)"
    )


def q_text(q: Any) -> str:
    """``0`` for the zero configuration (as the report writes it), else ``(0.1, 0, 0.05)``."""
    values = [float(v) for v in q]
    if not any(values):
        return "0"
    return "(" + ", ".join(f"{v:g}" for v in values) + ")"


def _symbolic(matrix: Any) -> Any:
    """A sympy matrix or expression as nested lists: a float where the entry is a number."""
    import sympy as sp

    from ppp_pin.model.notation import to_text

    if isinstance(matrix, tuple):
        return [_symbolic(item) for item in matrix]
    if isinstance(matrix, sp.MatrixBase):
        rows = [[_symbolic(matrix[i, j]) for j in range(matrix.cols)] for i in range(matrix.rows)]
        return [row[0] for row in rows] if matrix.cols == 1 else rows
    expr = sp.sympify(matrix)
    if not expr.free_symbols:
        return number(float(expr))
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


def _tau_text(B: np.ndarray, C_dq: np.ndarray, g: np.ndarray, names: Sequence[str]) -> list[str]:
    """τ_i = Σ_j B_ij q̈_j + (C q̇)_i + g_i as text, from numbers (report §4.2)."""
    import sympy as sp

    from ppp_pin.model.notation import to_text

    ddq = [sp.Symbol(f"{name}_ddot", real=True) for name in names]
    out = []
    for i in range(len(g)):
        expr = sum(sp.Rational(repr(number(B[i, j]))) * ddq[j] for j in range(len(g)))
        expr += sp.Rational(repr(number(C_dq[i] + g[i])))
        out.append(to_text(expr, unicode=False))
    return out


def _operational_numbers(robot: Robot, q: np.ndarray, dq: np.ndarray) -> dict[str, Any] | str:
    """B_A, C_A ẋ, g_A and J̇_A q̇ at (q, q̇), or the reason the position task has no model
    there."""
    rank, sigma_min = _position_rank(robot, q)
    if rank < 3:
        where = "a singular configuration: give another --q" if robot.nv >= 3 else (
            f"the robot has {robot.nv} joint(s) for a 3-coordinate task"
        )
        return (
            f"B_A = (J_A B^-1 J_A^T)^-1 does not exist: the position Jacobian has rank "
            f"{rank} < 3 at this q, sigma_min = {sigma_min:.3g} ({where})"
        )
    operational = dynamics.operational_space(robot, q, dq)
    return {
        "B_A": numeric(operational.B_A),
        "C_A_xdot": numeric(operational.C_A_xdot),
        "g_A": numeric(operational.g_A),
        "J_A_dot_dq": numeric(dynamics.task_jacobian_dot_times_dq(robot, q, dq)),
    }


def _zyz_branches(R_E: np.ndarray) -> dict[str, Any]:
    """Both ZYZ Euler-angle branches of R_E with the error of the rotation they rebuild."""
    branches = {}
    for branch in (1, -1):
        angles = kinematics.euler_zyz(R_E, branch=branch)  # sin θ = 0: φ = 0 by convention
        branches["theta_positive" if branch == 1 else "theta_negative"] = {
            "branch": branch,
            "angles": numeric(angles),
            "angles_over_pi": numeric(angles / np.pi),
            "rebuild_error": float(np.abs(kinematics.rotation_zyz(angles) - R_E).max()),
        }
    return branches


def _with(note: str, remark: str | None) -> str:
    return note if remark is None else f"{note}; {remark}"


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
        robot: any serial robot (:func:`ppp_pin.robots.resolve_robot`); ``None`` is the
            report's PPP with its card ``urdf/ppp.toml``.
        q: joint values [m or rad] (nv,) at which every numeric quantity is evaluated
            (default :func:`default_configuration`: 0 where 0 is inside a joint's range, else
            the middle, moved off a singularity of the position Jacobian); the keys keep their
            report names (``at_q0``...), top-level ``q`` says where (``q_choice`` why).
        dq: joint rates [m/s or rad/s] (nv,) of C q̇, τ and C_A ẋ (default 0); top-level
            ``dq``.
        symbolic_budget: wall-clock limit [s] of the symbolic derivation (None: no limit);
            the parts not derived in time are strings saying so, and
            ``robot["symbolic_skipped"]`` names them.
        card: the robot card the robot came from: its DH table is section 1.2 (otherwise
            the URDF's joint table is), and the report's remarks on its robot
            (:data:`REPORT_NOTES`) come with the PPP's card.
        chain_sink: a list that receives the :class:`~ppp_pin.model.symbolic.ChainModel`
            these sections were derived from (None when not derived), for a caller that
            checks it (the report's verification) without deriving it again.

    Returns:
        A dict with one entry per report section: ``dh_table`` (1.2), ``direct_kinematics``
        (1.3), ``inverse_kinematics`` (1.4), ``differential_kinematics`` (1.5),
        ``kinetic_energy`` (2.1), ``potential_energy`` (2.2), ``lagrangian`` (3.2), ``rne``
        (4.2), ``operational_space`` (5.2), plus ``robot``, ``q``, ``q_choice``, ``dq`` and
        ``full_precision`` (the exact expressions beside the printed ones). Matrices are
        nested lists; an entry is a float where it is a number and a sympy string
        (``"d1 + 0.2"``, ``"7.76*d1_ddot"``) where it depends on the state, written as a hand
        derivation (:func:`ppp_pin.model.notation.readable`); a symbolic part not derived is
        a string saying why.

    Raises:
        DimensionError, NonFiniteError: ``q`` or ``dq`` is not nv finite numbers.
    """
    from ppp_pin import ik
    from ppp_pin.model import symbolic
    from ppp_pin.model.notation import to_text
    from ppp_pin.robot import catalog as robots

    if robot is None:
        robot = robots.resolve_robot("ppp")
        card = robots.robot_card("ppp") if card is None else card
    if q is None:
        values, choice = default_configuration(robot)
    else:
        values, choice = _validate.vector("q", q, robot.nv), "given"
    rates = np.zeros(robot.nv) if dq is None else _validate.vector("dq", dq, robot.nv)
    q = configuration(robot, values)
    frames = frame_keys(robot, card)
    skip = unsupported = symbolic.symbolic_skip_reason(robot.model)
    no_dynamics = dynamics_reason(robot, card)
    notes = _report_notes(card)
    bodies = inertias(robot)
    with contextlib.ExitStack() as stack:
        # the symbolic derivation runs (in a child process, within its budget) while the
        # numeric sections are computed here
        result = None if skip else stack.enter_context(
            symbolic.chain_derivation(robot, frames, budget=symbolic_budget))  # fmt: skip
        T_base_ee = kinematics.forward(robot, q)
        R_E, target = T_base_ee[:3, :3], T_base_ee[:3, 3]
        solutions = ik.inverse_all(robot, target)
        prismatic = ik.is_all_prismatic(robot)
        try:
            analytical = numeric(kinematics.analytical_jacobian(robot, q))
        except ValueError as exc:
            analytical = f"not defined at this q: {exc}"
        rne = None if no_dynamics else dynamics.rne_model(robot, q, rates)
        operational = no_dynamics or _operational_numbers(robot, q, rates)
        chain = None
        if result is not None:
            try:
                chain = result()
            except URDFError as exc:  # not even the kinematics within the budget
                skip = str(exc)
    if chain_sink is not None:
        chain_sink.append(chain)

    def sym(field: str, dynamic: bool = True) -> Any:
        """A symbolic field as data, or the reason it is missing."""
        if dynamic and no_dynamics:
            return no_dynamics
        if chain is None:
            return skip
        value = getattr(chain, field)
        if value is None:
            return chain.missing(field) or chain.notes[-1]
        if field in ("T", "U"):
            return to_text(value, unicode=False)
        return _symbolic(value)

    def given(value: Any) -> Any:
        return no_dynamics if no_dynamics else value

    if card is not None:
        dh = {
            "section": "1.2",
            "convention": "standard DH, A = Rz(theta) Tz(d) Tx(a) Rx(alpha); angles rad, m; "
            "the joint variable adds to theta (revolute) or to d (prismatic)",
            "source": f"robot card {card.source}" if card.source else "robot card",
            "rows": card_rows(card),
        }
    else:
        dh = {
            "section": "1.2",
            "convention": "URDF joint table (no DH table: the robot did not come from a card): "
            "origin xyz [m] / rpy [rad] from the parent link, axis in the child frame",
            "source": "urdf",
            "rows": urdf_rows(robot),
        }
    dh["joint_limits"] = {
        name: [number(low) if np.isfinite(low) else None,
               number(high) if np.isfinite(high) else None]
        for name, low, high in zip(robot.joint_names, *limits(robot))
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
            f"; {unbounded}" if unbounded else f" within {symbolic_budget:g} s"
            if symbolic_budget is not None else ""
        )  # fmt: skip
        if skipped:
            parts = "; ".join(f"{symbolic.STAGE_TITLES[stage]}" for stage in skipped)
            symbolic_line += f"; not derived: {parts} ({next(iter(skipped.values()))}; "
            symbolic_line += "raise --symbolic-budget to derive them)"
    ik_note = ("every distinct solution inside the joint box of the position target p_E(q); "
               "for more than 3 joints they are a sample of a continuum")  # fmt: skip
    if prismatic:
        ik_note += "; the orientation is constant (no joint rotates): R_E for every q"
    at = f"at q = {q_text(values)}" + (f", dq = {q_text(rates)}" if rates.any() else "")
    return {
        "robot": {
            "name": robot.name,
            "urdf": str(robot.urdf),
            "ee_frame": robot.ee_frame,
            "joints": robot.joint_names,
            "joint_units": robot.joint_units,
            "gravity": numeric(robot.model.gravity.linear),
            "card": None if card is None or card.source is None else str(card.source),
            "symbolic": symbolic_line,
            "symbolic_budget": symbolic_budget,
            "symbolic_skipped": skipped,
            "dynamics": no_dynamics or "given (every moving joint moves mass)",
            "effort_limits": [
                None if not np.isfinite(e) else number(e) for e in robot.effort_limit
            ],
        },
        "q": numeric(values),
        "q_choice": choice,
        "dq": numeric(rates),
        "full_precision": {} if chain is None or no_dynamics else _full_precision(chain),
        "dh_table": dh,
        "direct_kinematics": {
            "section": "1.3",
            "symbolic": skip if chain is None else {
                key: _symbolic(value) for key, value in chain.transforms.items()
            },
            "at_q0_pinocchio": {
                key: numeric(kinematics.forward(robot, q, frame)) for key, frame in frames.items()
            },
        },
        "inverse_kinematics": {
            "section": "1.4",
            "closed_form": {} if chain is None else {
                key: to_text(value, unicode=False)
                for key, value in chain.inverse_kinematics.items()
            },
            "method": "closed form (all joints prismatic: p is affine in q)"
            if prismatic
            else "multi-start damped Gauss-Newton in the joint box (ppp_pin.ik.inverse_all)",
            "target": numeric(target),
            "solutions": [numeric(solution) for solution in solutions],
            "ee_position_at_q0": numeric(target),
            "ee_rotation": numeric(R_E),
            "ee_zyz": _zyz_branches(R_E),
            "note": _with(ik_note, notes.get("inverse_kinematics")),
        },
        "differential_kinematics": {
            "section": "1.5",
            "euler_angles": "ZYZ",
            "position_jacobian": sym("J_A", dynamic=False),
            "geometric_jacobian_at_q0": numeric(kinematics.geometric_jacobian(robot, q)),
            "analytical_jacobian_at_q0": analytical,
        },
        "kinetic_energy": {
            "section": "2.1",
            "links": [body["link"] for body in bodies],
            "masses": [body["mass"] for body in bodies],
            "inertias": bodies,
            "com_positions": sym("com_positions"),
            "partial_jacobians": sym("J_P"),
            "angular_jacobians": sym("J_O"),
            "B_rotational": sym("B_rotational"),
            "B": sym("B"),
            "T": sym("T"),
            "T_at_q0": given("T = 1/2 dq^T B(q) dq: B at q in section 4.2"),
        },
        "potential_energy": {
            "section": "2.2",
            "g0": numeric(robot.model.gravity.linear),
            "U": sym("U"),
            "U_at_q0": given(number(dynamics.potential_energy(robot, q))),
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
            "source": f"Pinocchio RNEA {at}: g = tau(q,0,0), C dq = tau(q,dq,0) - g, "
            "B e_i = tau(q,0,e_i) - g",
            "B": given(rne and numeric(rne.B)),
            "C_dq": given(rne and numeric(rne.C_dq)),
            "g": given(rne and numeric(rne.g)),
            "n": given(rne and numeric(rne.C_dq + rne.g)),
            "tau": given(rne and _tau_text(rne.B, rne.C_dq, rne.g, robot.joint_names)),
        },
        "operational_space": {
            "section": "5.2",
            "task": "position x = (x1, x2, x3) of the end effector, base frame",
            "J_A": sym("J_A", dynamic=False),
            "B_A": sym("B_A"),
            "C_A_xdot": sym("C_A_xdot"),
            "g_A": sym("g_A"),
            "u": sym("u"),
            "pinocchio_at_q0": operational,
            "note": _with("symbolic B_A, C_A xdot, g_A in q (x = p_E(q)); numbers at q and dq",
                          notes.get("operational_space")),
        },
    }
