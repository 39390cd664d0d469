"""What the outputs read of a run: :class:`Run`, the protocol an experiment's result
(:class:`ppp_pin.experiments.ExperimentResult`) fulfils.

The outputs (:mod:`ppp_pin.plotting`, :mod:`ppp_pin.run_summary`, :mod:`ppp_pin.display`,
:mod:`ppp_pin.viewer`) take any object with these attributes, so that they sit below the
experiments and import nothing of theirs; a bare simulation is shown as the run
:func:`shown` gives (the experiments' result of it, which the package installs).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import TYPE_CHECKING, Any, Protocol

if TYPE_CHECKING:
    import numpy as np

    from ppp_pin.sim import SimulationResult


class Run(Protocol):
    """One run as the outputs read it (see :class:`ppp_pin.experiments.ExperimentResult`).

    Attributes:
        spec: its ``name``, report ``section``, ``figures`` and ``title``.
        robot: the robot's name; ``robot_load``: the keyword arguments of
            :func:`ppp_pin.robot.load_robot` that rebuild it (None: the packaged PPP).
        sim: the simulation's arrays (:class:`~ppp_pin.sim.SimulationResult`).
        controller: the law and its gains; ``config``: the configuration it ran with;
            ``environment``: the contact plane's parameters (None: free motion).
        setup: a derived set-up's rule (None: the report's); ``notes``, ``metrics``,
            ``arrays``: what the run adds to the simulation.
    """

    spec: Any
    robot: str
    sim: SimulationResult
    controller: Mapping[str, Any]
    config: Any
    environment: Mapping[str, Any] | None
    metrics: Mapping[str, Any]
    notes: tuple[str, ...]
    arrays: Mapping[str, np.ndarray]
    robot_load: Mapping[str, Any] | None
    setup: Mapping[str, Any] | None

    @property
    def name(self) -> str: ...

    @property
    def title(self) -> str: ...

    def npz_arrays(self) -> dict[str, np.ndarray]: ...


#: ``shown(sim) -> Run``: how a bare simulation is shown (:func:`shown`), installed by the
#: package on import (``ppp_pin/__init__.py``: the experiments' result of it, named
#: ``simulate``), so that the simulation, below the outputs and the experiments, imports neither.
_shown: Callable[[Any], Run] | None = None


def show_with(shown_as: Callable[[Any], Run]) -> None:
    """Install ``shown_as(sim) -> Run``, how :func:`shown` shows a bare simulation."""
    global _shown
    _shown = shown_as


def shown(sim: SimulationResult) -> Run:
    """The run a bare :class:`~ppp_pin.sim.SimulationResult` is shown as: its plot, table and
    notebook view are that run's (:meth:`~ppp_pin.sim.SimulationResult.shown`)."""
    if _shown is None:  # pragma: no cover - ppp_pin/__init__.py installs it on import
        raise RuntimeError("no way to show a bare simulation is installed (import ppp_pin)")
    return _shown(sim)
