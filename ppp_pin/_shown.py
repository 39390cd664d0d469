"""How a bare simulation is shown: the run :func:`shown` gives, installed by the package.

:meth:`ppp_pin.sim.SimulationResult.plot`, ``to_pandas`` and ``_repr_html_`` are those of the
experiments' result of the simulation; the simulation sits below the outputs and the
experiments and imports neither, so the package (``ppp_pin/__init__.py``, above both) installs
that result here on import (:func:`show_with`). This module imports nothing.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

#: ``shown(sim) -> run``: the experiments' result of a bare simulation, named ``simulate``
#: (:func:`ppp_pin.experiments.result.result_of`); None until the package installs it.
_shown: Callable[[Any], Any] | None = None


def show_with(shown_as: Callable[[Any], Any]) -> None:
    """Install ``shown_as(sim) -> Run``, how :func:`shown` shows a bare simulation."""
    global _shown
    _shown = shown_as


def shown(sim: Any) -> Any:
    """The run a bare :class:`~ppp_pin.sim.SimulationResult` is shown as: its plot, table and
    notebook view are that run's (:meth:`~ppp_pin.sim.SimulationResult.shown`)."""
    if _shown is None:  # pragma: no cover - ppp_pin/__init__.py installs it on import
        raise RuntimeError("no way to show a bare simulation is installed (import ppp_pin)")
    return _shown(sim)
