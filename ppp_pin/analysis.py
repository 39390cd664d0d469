"""Closed-loop analysis of the catalogue's experiments by name: the linear theory beside the
simulation (issue 15).

The theory itself lives in :mod:`ppp_pin.theory` and knows no experiment catalogue
(:mod:`~ppp_pin.theory.loop`: :class:`ClosedLoop`; :mod:`~ppp_pin.theory.linearize`: the
equilibrium, A = ∂f/∂X, the sampled loop; :mod:`~ppp_pin.theory.response`:
:class:`Analysis`, :func:`analyze_loop` and the equations; :mod:`~ppp_pin.theory.compare`;
:mod:`~ppp_pin.theory.design`: :func:`pd_gains`). This module adds what needs the catalogue
(:func:`analyze` of an experiment's name, :func:`experiment_loop`, :func:`analysable`,
:func:`beside`) and re-exports the theory's public names, as before.

Any robot: ``analyze(name, robot=R, ee=FRAME)`` analyses the loop ``experiments.run(name,
robot=R)`` runs, R's plant under the set-up derived for it (:mod:`ppp_pin.experiments.derived`,
the configuration's ``law(robot)``); a family that does not fit R raises the
:class:`~ppp_pin.errors.ExperimentError` that says why and which robots fit.

>>> from ppp_pin import analysis
>>> result = analysis.analyze("joint_pd_gravity")
>>> first = result.modes[0]
>>> round(first["zeta"], 3)
0.718
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from ppp_pin import experiments, theory
from ppp_pin.errors import InvalidArgumentError
from ppp_pin.robot import Robot
from ppp_pin.settling import settling_time
from ppp_pin.theory import *  # noqa: F403  (the theory's public names, re-exported here)
from ppp_pin.theory import Analysis, Beside, ClosedLoop, analyze_loop, covers
from ppp_pin.theory.runs import compared

__all__ = [
    *theory.__all__,
    "analysable",
    "analyze",
    "beside",
    "experiment_loop",
    "settling_time",
]


def experiment_loop(
    name: str,
    robot: Any = None,
    ee: str | None = None,
    derive: bool | None = None,
    **overrides: Any,
) -> ClosedLoop:
    """The :class:`ClosedLoop` of experiment ``name`` (its configuration with ``overrides``),
    built from the configuration's fields as the experiment's runner builds its law
    (``config.law(robot)``).

    ``robot``, ``ee`` and ``derive`` as :func:`ppp_pin.experiments.config`: a built-in name, a
    URDF or robot-card path or a loaded :class:`~ppp_pin.robot.Robot`; on any robot but the
    experiment's own the loop is that robot's under the set-up derived for it
    (:mod:`ppp_pin.experiments.derived`).

    Raises:
        ExperimentError: an unknown name or override, or a family that does not fit the robot
            (the message says why and which robots do).
        InvalidArgumentError: an experiment the analysis does not cover.
    """
    config = experiments.config(name, robot, ee, derive, **overrides)
    label = getattr(name, "name", name)
    return config_loop(config, robot if isinstance(robot, Robot) else None, label)


def config_loop(config: Any, robot: Robot | None = None, name: str = "") -> ClosedLoop:
    """:func:`ppp_pin.theory.loop.config_loop`, a configuration the analysis does not cover
    refused with the catalogue's experiments it does cover (:func:`analysable`).

    Raises:
        InvalidArgumentError: a configuration the analysis does not cover.
    """
    if not covers(config):
        raise InvalidArgumentError(
            f"no analysis for experiment {name!r} ({type(config).__name__}); analysed: "
            f"{', '.join(analysable())}"
        )
    return theory.config_loop(config, robot, name)


def analysable() -> tuple[str, ...]:
    """The experiments of the catalogue :func:`analyze` covers."""
    return tuple(name for name in experiments.names() if covers(experiments.get(name).config()))


def analyze(
    name: str,
    robot: Any = None,
    ee: str | None = None,
    derive: bool | None = None,
    **overrides: Any,
) -> Analysis:
    """:func:`analyze_loop` of experiment ``name`` with its configuration's ``overrides``, on
    ``robot`` (:func:`experiment_loop`: the PPP's report set-up by default, on another robot
    the set-up derived for it, as :func:`ppp_pin.experiments.run` runs it; ``name`` may be
    an :class:`~ppp_pin.Experiment` of your own)."""
    label = getattr(name, "name", name)
    return analyze_loop(experiment_loop(name, robot, ee, derive, **overrides), label)


def beside(
    result: Any,
    overrides: Mapping[str, Any] | None = None,
    choice: Mapping[str, Any] | None = None,
) -> Beside:
    """The theory of experiment ``result.name`` beside the run (an ExperimentResult): the
    analysis of the catalogue's configuration with ``overrides`` (those the run was made with)
    on ``choice`` (its ``robot=``, ``ee=``), compared with the run
    (:func:`ppp_pin.theory.runs.compared`). A run on a derived set-up without ``choice`` gets
    no guess. Of the very configuration a run was made with: :func:`ppp_pin.theory.of_run`
    (also what a run of an experiment of your own, which has no catalogue entry, gets).
    """
    if result.name not in experiments.REGISTRY:
        return theory.of_run(result)
    choice = dict(choice or {})
    if getattr(result, "setup", None) is not None and not choice:
        return Beside(None, None, "none: the run's robot is not given (choice=)")
    return compared(result, lambda: analyze(result.name, **choice, **dict(overrides or {})))
