"""The report's scopes as matplotlib figures (no pyplot, no global state).

One figure per experiment: positions against their references on the left (joint values, or
end-effector coordinates for operational-space experiments, with the environment's rest
position), joint torques with the saturation on the right, and where they apply the contact
force against the desired force and the parameter estimates against the true parameters.
"""

from __future__ import annotations

import os
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from matplotlib.figure import Figure

    from ppp_pin.experiments import ExperimentResult

__all__ = ["save_scope", "scope"]

_AXES = ("x", "y", "z")


def _position_panels(result: ExperimentResult) -> tuple[str, np.ndarray, dict[str, np.ndarray]]:
    signals = result.sim.signals
    if "x_d" in signals or ("q_d" not in signals and result.spec.section >= 9):
        references = {"x_d": signals["x_d"]} if "x_d" in signals else {}
        if "x_t" in signals:
            references["x_t"] = signals["x_t"]
        if "x_F" in signals and "x_d" not in signals:
            references["x_F"] = signals["x_F"]
        return "x", result.sim.x, references
    references = {"q_d": signals["q_d"]} if "q_d" in signals else {}
    return "q", result.sim.q, references


def scope(result: ExperimentResult) -> Figure:
    """The experiment's scope figure."""
    from matplotlib.figure import Figure

    sim = result.sim
    kind, actual, references = _position_panels(result)
    coords = actual.shape[1]
    nv = sim.tau.shape[1]
    show_force = sim.environment is not None or "f_d" in sim.signals
    show_theta = "theta_hat" in sim.signals
    show_identity = "identity_lhs" in result.arrays and "identity_rhs" in result.arrays
    rows = max(coords, nv)
    extra = int(show_force) + int(show_theta) + int(show_identity)
    figure = Figure(figsize=(11, 2.0 * (rows + extra) + 0.8), layout="constrained")
    grid = figure.add_gridspec(rows + extra, 2)
    figure.suptitle(f"§{result.spec.section} {result.spec.title} ({result.name})")
    t = sim.t
    for i in range(coords):
        axis = figure.add_subplot(grid[i, 0])
        if kind == "x":
            label, unit = f"{_AXES[i]}_e", "m"
        else:
            label = sim.joint_names[i] if i < len(sim.joint_names) else f"q{i + 1}"
            unit = sim.joint_units[i] if i < len(sim.joint_units) else "m or rad"
        axis.plot(t, actual[:, i], label=label, color="C0")
        for j, (ref_name, ref) in enumerate(references.items()):
            axis.plot(t, ref[:, i], "--", label=ref_name, color=f"C{j + 1}")
        env = sim.environment
        if kind == "x" and env is not None and abs(env.normal[i]) > 0.5:
            axis.axhline(env.rest_position[i], color="k", ls=":", lw=1, label="x_r (rest)")
        axis.set_ylabel(f"{label} [{unit}]")
        axis.grid(alpha=0.3)
        axis.legend(loc="best", fontsize=7)
    if "phi" in result.arrays and rows >= coords + 3:
        _orientation_panels(result, figure, [grid[coords + j, 0] for j in range(3)])
    for i in range(nv):
        axis = figure.add_subplot(grid[i, 1])
        axis.plot(t, sim.tau[:, i], color="C3", label=f"τ{i + 1} applied")
        if sim.saturated:
            axis.plot(t, sim.tau_command[:, i], color="C7", lw=0.8, alpha=0.6, label="commanded")
        limit = sim.torque_limit[i]
        if np.isfinite(limit):
            for sign in (1, -1):
                axis.axhline(sign * limit, color="k", ls=":", lw=0.8)
        unit = sim.joint_units[i] if i < len(sim.joint_units) else ""
        axis.set_ylabel(f"τ{i + 1} [{ {'m': 'N', 'rad': 'N m'}.get(unit, 'N or N m') }]")
        axis.grid(alpha=0.3)
        axis.legend(loc="best", fontsize=7)
    row = rows
    if show_force:
        axis = figure.add_subplot(grid[row, :])
        normal = sim.environment.n if sim.environment is not None else np.array([0.0, 1.0, 0.0])
        axis.plot(t, sim.h_e @ normal, label="f_e (along n)", color="C0")
        if "f_d" in sim.signals:
            f_d = sim.signals["f_d"]  # (N, 3), the force part for a pose task too
            axis.plot(t, f_d @ normal, "--", label="f_d", color="C1")
        axis.set_ylabel("force [N]")
        axis.grid(alpha=0.3)
        axis.legend(loc="best", fontsize=7)
        row += 1
    if show_theta:
        axis = figure.add_subplot(grid[row, :])
        estimates = sim.signals["theta_hat"]
        truth = result.arrays.get("theta")
        names = list(result.controller.get("parameters", []))
        for i in range(estimates.shape[1]):
            name = names[i] if i < len(names) else str(i + 1)
            axis.plot(t, estimates[:, i], color=f"C{i}", label=f"θ̂ {name}")
            if truth is not None:
                axis.axhline(float(truth[i]), color=f"C{i}", ls="--", lw=0.8)
        axis.set_ylabel("θ̂ (dashed: true θ)")
        axis.grid(alpha=0.3)
        axis.legend(loc="best", fontsize=7, ncol=4)
        row += 1
    if show_identity:
        _identity_panels(result, figure, grid[row, :])
    for axis in figure.axes:
        if axis.get_subplotspec().is_last_row():
            axis.set_xlabel("t [s]")
    return figure


def _identity_panels(result: ExperimentResult, figure: Figure, cell: object) -> None:
    """A steady-state identity ``lhs = rhs`` (report figures 31, 35), one panel per component.

    Drawn from ``result.arrays["identity_lhs"]``, ``["identity_rhs"]`` (N, 3), labelled by the
    two sides of ``result.metrics["identity"]``.
    """
    lhs, rhs = result.arrays["identity_lhs"], result.arrays["identity_rhs"]
    text = str(result.metrics.get("identity", "lhs = rhs"))
    left, _, right = text.partition(" = ")
    cells = cell.subgridspec(1, lhs.shape[1])  # type: ignore[attr-defined]
    for i in range(lhs.shape[1]):
        axis = figure.add_subplot(cells[0, i])
        axis.plot(result.sim.t, lhs[:, i], color="C0", label=left or "lhs")
        axis.plot(result.sim.t, rhs[:, i], "--", color="C1", label=right or "rhs")
        axis.set_title(f"{_AXES[i] if i < len(_AXES) else i} component", fontsize=8)
        axis.grid(alpha=0.3)
        axis.legend(loc="best", fontsize=7)


def _orientation_panels(result: ExperimentResult, figure: Figure, cells: list[object]) -> None:
    """ZYZ angles φ_e (``arrays["phi"]``, (N, 3)) against φ_d of a pose task: the logged
    ``phi_d`` signal, or ``arrays["phi_d"]`` where the experiment derived one."""
    phi = result.arrays["phi"]
    phi_d = result.arrays.get("phi_d", result.sim.signals.get("phi_d"))
    for j, (cell, label) in enumerate(zip(cells, ("φ", "θ", "ψ"))):
        axis = figure.add_subplot(cell)
        axis.plot(result.sim.t, phi[:, j], color="C0", label=f"{label}_e")
        if phi_d is not None:
            axis.plot(result.sim.t, phi_d[:, j], "--", color="C1", label=f"{label}_d")
        axis.set_ylabel(f"{label} [rad]")
        axis.grid(alpha=0.3)
        axis.legend(loc="best", fontsize=7)


def save_scope(result: ExperimentResult, path: str | os.PathLike[str], dpi: int = 90) -> None:
    """Render :func:`scope` to a PNG file at ``path``."""
    figure = scope(result)
    figure.savefig(path, format="png", dpi=dpi)
