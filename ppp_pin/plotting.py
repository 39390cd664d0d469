"""The report's scopes as matplotlib figures (no pyplot, no global state).

One figure per experiment (:func:`scope` returns it, :func:`save_scope` writes it as a PNG):

- left, positions against their references, one panel per coordinate: joint values, or
  end-effector coordinates for operational-space experiments, with the environment's rest
  position; a joint's limit is drawn (dashed) where the joint comes within 10 % of its range
  (on the task axis it moves, for a Cartesian robot such as the PPP);
- for the report's figures of positions and velocities (§7, figures 9-10, and the scopes of
  §10) a middle column of velocities against the reference velocities;
- right, the joint torques with the saturation;
- where they apply, the contact force against the desired force, the parameter estimates θ̂
  against the true θ (one panel per parameter), and the steady-state identities of the
  report's figures 31 and 35, one panel per component.

Every axis shows its values in full (no offset such as "1e-5+2.69e-1"), so a micrometre
wiggle reads as one.
"""

from __future__ import annotations

import os
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

    from ppp_pin.sim.result import Run

__all__ = ["DPI", "LEGEND_FONTSIZE", "LIMIT_MARGIN", "save_scope", "scope"]

#: Resolution of the saved PNG [dots per inch].
DPI = 150
#: Legend text size [pt]: readable at :data:`DPI`.
LEGEND_FONTSIZE = 9
#: A joint's limit is drawn when the joint comes within this fraction of its range of it.
LIMIT_MARGIN = 0.1
#: Report sections whose scopes show positions and velocities (captions of figures 9, 10 and
#: the text of §10: "the following scopes represent position and velocities").
VELOCITY_SECTIONS = frozenset({7, 10})
#: The smallest span of a position axis [m or rad]: a flat line stays flat.
_MIN_POSITION_SPAN = 1e-3

_AXES = ("x", "y", "z")


def _position_panels(result: Run) -> tuple[str, np.ndarray, dict[str, np.ndarray]]:
    """``("x" or "q", actual (N, n), {reference name: (N, n)})``."""
    signals = result.sim.signals
    if "x_d" in signals or ("q_d" not in signals and result.spec.section >= 9):
        references = {"d": signals["x_d"]} if "x_d" in signals else {}
        if "x_t" in signals:
            references["t"] = signals["x_t"]
        if "x_F" in signals and "x_d" not in signals:
            references["F"] = signals["x_F"]
        return "x", result.sim.x, references
    references = {"d": signals["q_d"]} if "q_d" in signals else {}
    return "q", result.sim.q, references


def _robot(result: Run) -> Any:
    """The simulated robot (the one the simulation holds, else rebuilt), or None where it
    cannot be rebuilt."""
    from ppp_pin.robot.catalog import rebuild_robot

    robot = getattr(result.sim, "robot", None)
    if robot is None:
        try:
            robot = rebuild_robot(result.robot, result.robot_load)
        except (OSError, ValueError):  # URDFError is a ValueError
            return None
    return robot if robot.nq == result.sim.q.shape[1] else None


def _joint_range(robot: Any) -> tuple[np.ndarray, np.ndarray]:
    """The robot's joint limits (lower, upper) [m or rad]."""
    return np.asarray(robot.q_lower, dtype=float), np.asarray(robot.q_upper, dtype=float)


def task_axes_of_joints(robot: Any, q: np.ndarray, x: np.ndarray) -> list[tuple[int, float,
                                                                               float]] | None:
    """For a Cartesian robot (the PPP), ``[(joint j, sign s, offset c)]`` per task axis with
    x_i = s q_j + c, so a joint limit is a line on the task axis; None for any other robot.

    The position Jacobian must be a signed permutation and the same at the first and last
    configuration (J_P of the PPP is constant, E5 of the errata).
    """
    from ppp_pin import kinematics

    if robot.nv != 3 or x.shape[1] != 3:
        return None
    first = kinematics.geometric_jacobian(robot, q[0])[:3]
    last = kinematics.geometric_jacobian(robot, q[-1])[:3]
    if not np.allclose(first, last, atol=1e-12):
        return None
    rounded = np.round(first)
    if not np.allclose(first, rounded, atol=1e-12) or not np.array_equal(
        np.abs(rounded).sum(axis=0), np.ones(3)
    ) or not np.array_equal(np.abs(rounded).sum(axis=1), np.ones(3)):
        return None
    out = []
    for i in range(3):
        j = int(np.argmax(np.abs(rounded[i])))
        sign = float(rounded[i, j])
        out.append((j, sign, float(x[0, i] - sign * q[0, j])))
    return out


def limits_to_draw(values: np.ndarray, lower: float, upper: float) -> list[tuple[str, float]]:
    """The limits a joint's trajectory ``values`` comes within :data:`LIMIT_MARGIN` of.

    Returns ``[("lower", q_min), ("upper", q_max)]`` or part of it; nothing for a joint with
    an infinite range.
    """
    if not (np.isfinite(lower) and np.isfinite(upper)) or upper <= lower:
        return []
    margin = LIMIT_MARGIN * (upper - lower)
    drawn = []
    if np.min(values) <= lower + margin:
        drawn.append(("lower", float(lower)))
    if np.max(values) >= upper - margin:
        drawn.append(("upper", float(upper)))
    return drawn


def _hold_scale(axis: Axes, minimum: float) -> None:
    """Widen the y range to at least ``minimum`` about its centre (a tiny motion stays tiny)."""
    low, high = axis.get_ylim()
    if high - low < minimum:
        middle = 0.5 * (low + high)
        axis.set_ylim(middle - 0.5 * minimum, middle + 0.5 * minimum)


def _finish(axis: Axes, ylabel: str) -> None:
    axis.set_ylabel(ylabel)
    axis.grid(alpha=0.3)
    axis.legend(loc="best", fontsize=LEGEND_FONTSIZE)


def _coordinate(kind: str, result: Run, i: int) -> tuple[str, str, str]:
    """(panel name, unit, subscript) of coordinate ``i``."""
    sim = result.sim
    if kind == "x":
        return _AXES[i], "m", _AXES[i]
    name = sim.joint_names[i] if i < len(sim.joint_names) else f"q{i + 1}"
    unit = sim.joint_units[i] if i < len(sim.joint_units) else "m or rad"
    return name, unit, str(i + 1)


def _positions(result: Run, figure: Figure, cells: list[Any]) -> None:
    sim = result.sim
    kind, actual, references = _position_panels(result)
    robot = _robot(result)
    joint_range = None if robot is None else _joint_range(robot)
    mapping = None
    if kind == "x" and robot is not None:
        mapping = task_axes_of_joints(robot, sim.q, sim.x)
    for i, cell in enumerate(cells):
        axis = figure.add_subplot(cell)
        name, unit, sub = _coordinate(kind, result, i)
        axis.plot(sim.t, actual[:, i], color="C0", label=f"${kind}_{{e,{sub}}}$"
                  if kind == "x" else name)
        for j, (ref_name, ref) in enumerate(references.items()):
            axis.plot(sim.t, ref[:, i], "--", color=f"C{j + 1}",
                      label=f"${kind}_{{{ref_name},{sub}}}$")
        env = sim.environment
        if kind == "x" and env is not None and abs(env.normal[i]) > 0.5:
            axis.axhline(env.rest_position[i], color="k", ls=":", lw=1,
                         label=f"$x_{{r,{sub}}}$ (rest)")
        if joint_range is not None and kind == "q":
            for side, value in limits_to_draw(actual[:, i], *(r[i] for r in joint_range)):
                axis.axhline(value, color="C3", ls="--", lw=1.2, gid=f"joint-limit-{side}",
                             label=f"{side} limit {value:g} {unit}")
        elif joint_range is not None and mapping is not None:
            j, sign, offset = mapping[i]
            joint = sim.joint_names[j] if j < len(sim.joint_names) else f"q{j + 1}"
            for side, value in limits_to_draw(sim.q[:, j], *(r[j] for r in joint_range)):
                axis.axhline(sign * value + offset, color="C3", ls="--", lw=1.2,
                             gid=f"joint-limit-{side}",
                             label=f"{joint} {side} limit ({joint} = {value:g} m)")
        _hold_scale(axis, _MIN_POSITION_SPAN)
        _finish(axis, f"{name} [{unit}]")


def _velocities(result: Run, figure: Figure, cells: list[Any]) -> None:
    """ẋ_e (from the logged x by central differences) or q̇ against the reference's."""
    sim = result.sim
    kind, _, _ = _position_panels(result)
    if kind == "x":
        actual, reference = np.gradient(sim.x, sim.t, axis=0), sim.signals.get("dx_d")
    else:
        actual, reference = sim.dq, sim.signals.get("dq_d")
    for i, cell in enumerate(cells):
        axis = figure.add_subplot(cell)
        name, unit, sub = _coordinate(kind, result, i)
        label = rf"$\dot x_{{e,{sub}}}$" if kind == "x" else rf"$\dot q_{sub}$"
        axis.plot(sim.t, actual[:, i], color="C0", label=label)
        if reference is not None:
            axis.plot(sim.t, reference[:, i], "--", color="C1",
                      label=rf"$\dot {kind}_{{d,{sub}}}$")
        _finish(axis, f"d{name}/dt [{unit}/s]")


def _torques(result: Run, figure: Figure, cells: list[Any]) -> None:
    sim = result.sim
    for i, cell in enumerate(cells):
        axis = figure.add_subplot(cell)
        axis.plot(sim.t, sim.tau[:, i], color="C3", label=rf"$\tau_{i + 1}$ applied")
        if sim.saturated:
            axis.plot(sim.t, sim.tau_command[:, i], color="C7", lw=0.8, alpha=0.6,
                      label="commanded")
        reaction = sim.stop_reaction
        if reaction is not None and np.any(reaction[:, i]):
            axis.plot(sim.t, reaction[:, i], color="C4", lw=0.8,
                      label=rf"end stop's reaction on joint {i + 1}")
        limit = sim.torque_limit[i]
        if np.isfinite(limit):
            for sign in (1, -1):
                axis.axhline(sign * limit, color="k", ls=":", lw=0.8)
        from ppp_pin.robot import joint_quantity_units

        unit = sim.joint_units[i] if i < len(sim.joint_units) else ""
        _finish(axis, f"τ{i + 1} [{joint_quantity_units([unit], 'effort')[0]}]")


def _force(result: Run, figure: Figure, cell: Any) -> None:
    sim = result.sim
    axis = figure.add_subplot(cell)
    normal = sim.environment.n if sim.environment is not None else np.array([0.0, 1.0, 0.0])
    axis.plot(sim.t, sim.h_e @ normal, color="C0", label="$f_e$ (along n)")
    if "f_d" in sim.signals:
        axis.plot(sim.t, sim.signals["f_d"] @ normal, "--", color="C1", label="$f_d$")
    _finish(axis, "force [N]")


def _estimates(result: Run, figure: Figure, cell: Any) -> None:
    r"""θ̂ (solid) against the true θ (dashed), one panel per parameter.

    Drawn as mathtext ``$\hat{\theta}$``: a combining hat (θ̂) renders as a plain θ in
    matplotlib's fonts, so estimate and truth would read the same.
    """
    estimates = result.sim.signals["theta_hat"]
    truth = result.arrays.get("theta")
    names = list(result.controller.get("parameters", []))
    if estimates.shape[1] > ESTIMATES_PER_ROW:
        _estimate_errors(result, figure, cell, estimates, truth)
        return
    cells = cell.subgridspec(1, estimates.shape[1])
    for i in range(estimates.shape[1]):
        name = names[i] if i < len(names) else str(i + 1)
        axis = figure.add_subplot(cells[0, i])
        axis.plot(result.sim.t, estimates[:, i], color="C0",
                  label=rf"$\hat{{\theta}}_{{{i + 1}}}$ estimate")
        if truth is not None:
            axis.axhline(float(truth[i]), color="k", ls="--", lw=1.2,
                         label=rf"$\theta_{{{i + 1}}}$ = {float(truth[i]):.4g} true")
        axis.set_title(f"θ{i + 1}: {name}", fontsize=LEGEND_FONTSIZE + 1)
        _finish(axis, rf"$\theta_{{{i + 1}}}$, $\hat{{\theta}}_{{{i + 1}}}$")


#: At most this many parameters get a panel each; more are drawn together as estimate errors.
ESTIMATES_PER_ROW = 6


def _estimate_errors(
    result: Run, figure: Figure, cell: Any, estimates: np.ndarray, truth: Any
) -> None:
    """The p estimates of a robot's own regressor in one panel: θ̂_i − θ_i (θ̂_i without a
    known θ), one line each, unlabelled (their names are the JSON's ``controller.parameters``,
    in order)."""
    axis = figure.add_subplot(cell)
    errors = estimates if truth is None else estimates - np.asarray(truth, dtype=float)
    axis.plot(result.sim.t, errors, lw=0.9)
    p = estimates.shape[1]
    what = "estimates" if truth is None else "estimate errors"
    axis.set_title(f"{what} of the {p} parameters (names: the JSON's controller.parameters)",
                   fontsize=LEGEND_FONTSIZE + 1)
    axis.grid(True, alpha=0.3)
    axis.set_ylabel(r"$\hat{\theta}_i$" if truth is None else r"$\hat{\theta}_i - \theta_i$")


def _identity(result: Run, figure: Figure, cell: Any) -> None:
    """A steady-state identity ``lhs = rhs`` (report figures 31, 35), one panel per component.

    Drawn from ``result.arrays["identity_lhs"]``, ``["identity_rhs"]`` (N, 3), labelled by the
    two sides of ``result.metrics["identity"]``: a force identity (K x_e = K x_r + f_d) in N,
    a position identity (x_e = x_d + C_F(...)) in m.
    """
    lhs, rhs = result.arrays["identity_lhs"], result.arrays["identity_rhs"]
    text = str(result.metrics.get("identity", "lhs = rhs"))
    left, _, right = text.partition(" = ")
    unit = identity_unit(result)
    cells = cell.subgridspec(1, lhs.shape[1])
    for i in range(lhs.shape[1]):
        component = _AXES[i] if i < len(_AXES) else str(i)
        axis = figure.add_subplot(cells[0, i])
        axis.plot(result.sim.t, lhs[:, i], color="C0", label=left or "lhs")
        axis.plot(result.sim.t, rhs[:, i], "--", color="C1", label=right or "rhs")
        axis.set_title(f"{component} component", fontsize=LEGEND_FONTSIZE + 1)
        _finish(axis, f"{component} [{unit}]")


def identity_unit(result: Run) -> str:
    """The unit of a steady-state identity (:func:`_identity`): N for a force identity
    (K x_e = K x_r + f_d), m for a position identity (x_e = x_d + C_F(...))."""
    left = str(result.metrics.get("identity", "lhs = rhs")).partition(" = ")[0]
    return "N" if left.lstrip().startswith("K") else "m"


def _orientation_panels(result: Run, figure: Figure, cells: list[Any]) -> None:
    """ZYZ angles φ_e (``arrays["phi"]``, (N, 3)) against φ_d of a pose task: the logged
    ``phi_d`` signal, or ``arrays["phi_d"]`` where the experiment derived one."""
    phi = result.arrays["phi"]
    phi_d = result.arrays.get("phi_d", result.sim.signals.get("phi_d"))
    for j, (cell, label) in enumerate(zip(cells, ("φ", "θ", "ψ"))):
        axis = figure.add_subplot(cell)
        axis.plot(result.sim.t, phi[:, j], color="C0", label=f"{label}_e")
        if phi_d is not None:
            axis.plot(result.sim.t, phi_d[:, j], "--", color="C1", label=f"{label}_d")
        _hold_scale(axis, _MIN_POSITION_SPAN)
        _finish(axis, f"{label} [rad]")


#: The last section of the report; experiments numbered beyond it are ppp-pin's own.
LAST_REPORT_SECTION = 15


def section_label(section: int) -> str:
    """``"§7"`` for a report section, ``"beyond the report"`` for ppp-pin's own experiments."""
    return f"§{section}" if section <= LAST_REPORT_SECTION else "beyond the report"


def scope(result: Run) -> Figure:
    """The experiment's scope figure (a matplotlib :class:`~matplotlib.figure.Figure`)."""
    from matplotlib.figure import Figure
    from matplotlib.ticker import ScalarFormatter

    sim = result.sim
    _, actual, _ = _position_panels(result)
    coords = actual.shape[1]
    nv = sim.tau.shape[1]
    show_velocity = result.spec.section in VELOCITY_SECTIONS
    show_force = sim.environment is not None or "f_d" in sim.signals
    show_theta = "theta_hat" in sim.signals
    show_identity = "identity_lhs" in result.arrays and "identity_rhs" in result.arrays
    rows = max(coords, nv)
    extra = int(show_force) + int(show_theta) + int(show_identity)
    columns = 3 if show_velocity else 2
    width = 14.0 if columns == 3 else 11.0  # [in]; the report page shows it about 1100 px wide
    figure = Figure(figsize=(width, 2.2 * (rows + extra) + 0.8), layout="constrained")
    grid = figure.add_gridspec(rows + extra, columns)
    title = f"{result.title} ({result.name})"
    if 1 <= result.spec.section <= LAST_REPORT_SECTION:  # a bare simulation is section 0
        title = f"§{result.spec.section} {title}"
    figure.suptitle(title)
    _positions(result, figure, [grid[i, 0] for i in range(coords)])
    if "phi" in result.arrays and rows >= coords + 3:
        _orientation_panels(result, figure, [grid[coords + j, 0] for j in range(3)])
    if show_velocity:
        _velocities(result, figure, [grid[i, 1] for i in range(coords)])
    _torques(result, figure, [grid[i, columns - 1] for i in range(nv)])
    row = rows
    for shown, draw in ((show_force, _force), (show_theta, _estimates),
                        (show_identity, _identity)):
        if shown:
            draw(result, figure, grid[row, :])
            row += 1
    for axis in figure.axes:
        formatter = ScalarFormatter(useOffset=False)
        axis.yaxis.set_major_formatter(formatter)
        axis.xaxis.set_major_formatter(ScalarFormatter(useOffset=False))
        if axis.get_subplotspec().is_last_row():
            axis.set_xlabel("t [s]")
    figure.set_dpi(DPI)
    return figure


def save_scope(result: Run, path: str | os.PathLike[str], dpi: int = DPI) -> None:
    """Render :func:`scope` to a PNG file at ``path`` (``dpi`` [dots per inch])."""
    figure = scope(result)
    figure.savefig(path, format="png", dpi=dpi)
