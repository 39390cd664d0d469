"""Pole plots of a closed-loop analysis (:mod:`ppp_pin.analysis`), for the report page.

``pole_plot(analysis, ax)`` draws on a Matplotlib axes pair given by the caller; nothing here
opens a window.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ppp_pin.analysis import Analysis

__all__ = ["pole_plot", "prediction_plot"]


def pole_plot(analysis: Analysis, ax: Any) -> Any:
    """The continuous eigenvalues in the s-plane and, if ``ax`` is a pair of axes, the discrete
    eigenvalues of Φ(dt) with the unit circle in the second.

    Args:
        analysis: an :class:`~ppp_pin.analysis.Analysis`.
        ax: one Matplotlib axes (s-plane only) or a sequence of two (s-plane, z-plane).

    Returns:
        ``ax``.
    """
    axes = list(ax) if isinstance(ax, (list, tuple, np.ndarray)) else [ax]
    s_plane = axes[0]
    poles = np.asarray(analysis.eigenvalues)
    s_plane.plot(poles.real, poles.imag, "x", color="tab:red", markersize=8, label="eigenvalues")
    s_plane.axvline(0.0, color="0.6", linewidth=0.8)
    s_plane.axhline(0.0, color="0.6", linewidth=0.8)
    s_plane.set_xlabel("Re s [1/s]")
    s_plane.set_ylabel("Im s [rad/s]")
    s_plane.set_title(f"{analysis.name}: s-plane")
    if len(axes) > 1 and analysis.discrete_eigenvalues is not None:
        z_plane = axes[1]
        angle = np.linspace(0.0, 2.0 * np.pi, 361)
        z_plane.plot(np.cos(angle), np.sin(angle), color="0.6", linewidth=0.8)
        z = np.asarray(analysis.discrete_eigenvalues)
        z_plane.plot(z.real, z.imag, "x", color="tab:blue", markersize=8)
        z_plane.set_aspect("equal")
        z_plane.set_xlabel("Re z")
        z_plane.set_ylabel("Im z")
        z_plane.set_title(
            f"z-plane, dt = {analysis.loop.dt:g} s, rho = {analysis.spectral_radius:.4f}"
        )
    return ax


def prediction_plot(analysis: Analysis, result: Any, ax: Any) -> Any:
    """The run's output y(t) (q or x_e, per component, solid) beside the linear loop's
    prediction y* + C δX(t) (dashed), with the 2 % settling times marked.

    Args:
        analysis: an :class:`~ppp_pin.analysis.Analysis` of the run's experiment.
        result: the run (an ExperimentResult or a SimulationResult).
        ax: a Matplotlib axes.

    Returns:
        ``ax``.
    """
    from ppp_pin.analysis import compare

    sim = getattr(result, "sim", result)
    loop = analysis.loop
    measured = sim.q if loop.task is None else sim.x
    comparison = compare(analysis, result)
    predicted_t = analysis.predicted["t"]
    predicted = comparison.equilibrium + analysis.predicted["error"]
    unit = "m or rad" if loop.task is None else "m"
    for i in range(measured.shape[1]):
        (line,) = ax.plot(sim.t, measured[:, i], label=f"run {i + 1}")
        ax.plot(predicted_t, predicted[:, i], "--", color=line.get_color(), label=f"linear {i + 1}")
    for value, style in (
        (comparison.predicted_settling_time, ":"),
        (comparison.measured_settling_time, "-."),
    ):
        if value is not None:
            ax.axvline(value, color="0.4", linestyle=style, linewidth=0.8)
    ax.set_xlabel("t [s]")
    ax.set_ylabel(f"output [{unit}]")
    ax.set_title(f"{analysis.name}: {comparison.verdict}", fontsize=9)
    ax.legend(fontsize=6, ncol=2)
    return ax
