"""The report's control experiments, by name, in report order.

>>> from ppp_pin import experiments
>>> experiments.names()[:2]
('joint_pd_gravity', 'joint_pd_no_gravity')
>>> result = experiments.run("joint_pd_gravity", duration=2.0)   # doctest: +SKIP
>>> result.save("out/")                                          # doctest: +SKIP

Each experiment is a frozen configuration (gains, reference, environment, simulation
settings) with the report's values as defaults; keyword overrides replace fields of it. The
registry maps each name to its :class:`ExperimentSpec`: the configuration's factory and the
function that runs it (each family's module lists its own in ``EXPERIMENTS``).

Any robot: ``run(name, robot=R)`` runs a report experiment (sections 6-15) on robot R (a
built-in name, a URDF or robot-card path, or a loaded :class:`~ppp_pin.robot.Robot`) with a
set-up derived from R by the rule of :mod:`ppp_pin.experiments.derived`; ``robot`` None or
``"ppp"`` (an experiment's own robot: ``"link1dof"`` for ``adaptive_1dof``, the arm of the
``ur5_*`` and ``panda_*`` experiments) keeps the report's set-up.

Your own: an :class:`Experiment` (:mod:`ppp_pin.experiments.experiment`) goes wherever a name
does: ``get``, ``config`` and ``run`` here (``robot=`` and ``ee=`` then replace its own), and so
the sweep, the viewer, the analysis and the report page.
"""

from __future__ import annotations

import dataclasses
import os
from typing import Any

import numpy as np

from ppp_pin import resources
from ppp_pin.errors import ExperimentError, PppPinError
from ppp_pin.experiments import adaptive, arms, derived, interaction, joint, operational
from ppp_pin.experiments.configuration import (
    ExperimentSpec,
    RunConfig,
    apply_overrides,
    is_derived,
    robot_of,
)
from ppp_pin.experiments.experiment import Experiment
from ppp_pin.experiments.result import ExperimentResult, derived_title
from ppp_pin.robot import Robot

__all__ = [
    "Experiment",
    "ExperimentResult",
    "ExperimentSpec",
    "RunConfig",
    "apply_overrides",
    "config",
    "get",
    "logged_columns",
    "names",
    "robot_for",
    "run",
    "runs_on",
    "specs",
    "title",
]

#: Every experiment by name, in report order.
REGISTRY: dict[str, ExperimentSpec] = {
    spec.name: spec
    for family in (joint, adaptive, operational, interaction, arms)
    for spec in family.EXPERIMENTS
}


def specs() -> tuple[ExperimentSpec, ...]:
    """Every experiment's specification, in report order."""
    return tuple(REGISTRY.values())


def names() -> tuple[str, ...]:
    """Every experiment name, in report order."""
    return tuple(REGISTRY)


def get(name: str | Experiment) -> ExperimentSpec:
    """The specification of ``name`` (an :class:`Experiment`'s own); raises
    :class:`ExperimentError` listing valid names."""
    if isinstance(name, Experiment):
        return name.spec
    spec = REGISTRY.get(name) if isinstance(name, str) else None
    if spec is None:
        raise ExperimentError(f"unknown experiment {name!r}; valid names: {', '.join(names())}")
    return spec


RobotArgument = str | os.PathLike[str] | Robot | None


def logged_columns(name: str, config: RunConfig) -> int | None:
    """Float64 values in one logged row of experiment ``name`` run with ``config``, counted on
    a run of :data:`~ppp_pin.resources.PROBE_STEPS` steps (None if that run fails): the
    ``count`` the memory guard of :mod:`ppp_pin.resources` is told."""
    spec = get(name)
    try:
        short = dataclasses.replace(config, duration=resources.PROBE_STEPS * config.dt)
        result = short.run(spec, robot_of(short)) if is_derived(short) else spec.run(short)
    except (PppPinError, ValueError, ArithmeticError):
        return None
    rows = len(result.sim.t)
    return sum(
        int(array[0].size)
        for array in result.npz_arrays().values()
        if array.ndim and array.shape[0] == rows
    )


def home_robot(name: str) -> str:
    """The robot experiment ``name`` was written for: ``ppp``, ``link1dof`` or an arm (its
    configuration's :attr:`~ppp_pin.experiments.RunConfig.home`)."""
    return get(name).config().home


def robot_for(name: str, config: RunConfig) -> Robot:
    """The robot experiment ``name`` runs on with ``config`` (of :func:`config`): a derived
    set-up's robot, else the experiment's own (:func:`home_robot`)."""
    from ppp_pin.robot.catalog import resolve_robot

    return robot_of(config) if is_derived(config) else resolve_robot(home_robot(name))


def runs_on(name: str, robot: RobotArgument = None) -> bool:
    """Whether the catalogue has a set-up of ``name`` for ``robot``: on the experiment's own
    robot (``robot`` None: its own), and on any robot for the report's families
    (:func:`ppp_pin.experiments.derived.families`); whether the robot fits the family (a 3-D
    task needs 3 or at least 6 joints) is for :func:`config` to say."""
    own = robot is None or (isinstance(robot, str) and robot == home_robot(name))
    return own or get(name).config().derives


def title(name: str, robot: RobotArgument = None, ee: str | None = None) -> str:
    """The title of ``run(name, robot=robot, ee=ee)``: the catalogue's on the experiment's own
    set-up, else :func:`~ppp_pin.experiments.result.derived_title` for the robot (as
    :attr:`ExperimentResult.title` reads it)."""
    spec = get(name)
    if _on_home(name, robot, ee, None):
        return spec.title
    robot = home_robot(name) if robot is None else robot
    return derived_title(spec.title, robot.name if isinstance(robot, Robot) else os.fspath(robot))


def _on_home(name: str, robot: RobotArgument, ee: str | None, derive: bool | None) -> bool:
    """Whether ``name`` runs its report set-up (True) or one derived from ``robot`` (False).
    An ``ee`` is a frame of a chosen robot: with ``robot`` None it is the experiment's own
    robot's, and the set-up is derived (an ``ee`` is never ignored)."""
    home = ee is None and (robot is None or (isinstance(robot, str) and robot == home_robot(name)))
    if derive is None:
        derive = not home
    if derive and not get(name).config().derives:
        raise ExperimentError(
            f"experiment {name!r} runs on the {home_robot(name)} only (with its own set-up); "
            f"on any robot run the report's families: {', '.join(derived.families())}"
        )
    return not derive


def _derived(
    name: str, robot: RobotArgument, ee: str | None
) -> tuple[RunConfig, Robot]:
    from ppp_pin.robot.catalog import resolve_robot

    get(name)
    robot = home_robot(name) if robot is None else robot
    loaded = resolve_robot(robot, ee=ee)
    label = loaded.name if isinstance(robot, Robot) else os.fspath(robot)
    return derived.derived_config(get(name).config(), name, loaded, label=label, ee=ee), loaded


def config(
    name: str,
    robot: RobotArgument = None,
    ee: str | None = None,
    derive: bool | None = None,
    **overrides: Any,
) -> RunConfig:
    """The configuration experiment ``name`` runs with (report defaults plus ``overrides``).

    Args:
        robot: None or ``"ppp"``: the report's set-up; any other robot (a built-in name, a
            URDF or card path, a :class:`~ppp_pin.robot.Robot`): the set-up derived from it
            (:mod:`ppp_pin.experiments.derived`).
        ee: its end-effector frame (default: the robot's own, else the chain's last frame).
        derive: force (True) or refuse (False) the derived set-up; default: derived on any
            robot but the experiment's own.
    """
    return _chosen(name, robot, ee, derive, overrides)[0]


def _chosen(
    name: str | Experiment,
    robot: RobotArgument,
    ee: str | None,
    derive: bool | None,
    overrides: dict[str, Any],
) -> tuple[RunConfig, Robot | None]:
    """The configuration of :func:`config` and the loaded robot of a derived set-up (None
    for the report's set-up and for an :class:`Experiment`, which loads its own)."""
    if isinstance(name, Experiment):
        if derive is False and (robot is not None or ee is not None):
            raise ExperimentError(f"{name.name!r} is your own experiment: derive=False "
                                  "(its report set-up) does not apply; omit derive")
        moved = {key: value for key, value in (("robot", robot), ("ee", ee)) if value}
        return name.with_fields(**moved).configured(**overrides), None
    if _on_home(name, robot, ee, derive):
        spec = get(name)
        return apply_overrides(spec.config(), overrides, name, spec.configure), None
    return _derived_run(name, robot, ee, overrides)


def _derived_run(
    name: str, robot: RobotArgument, ee: str | None, overrides: dict[str, Any]
) -> tuple[RunConfig, Robot]:
    """The derived configuration with ``overrides`` (its start-derived values recomputed,
    :func:`~ppp_pin.experiments.derived.follow_start`) and the loaded robot."""
    base, loaded = _derived(name, robot, ee)
    chosen = apply_overrides(base, overrides, name)
    return derived.follow_start(chosen, loaded, tuple(overrides)), loaded


def run(
    name: str | Experiment,
    robot: RobotArgument = None,
    ee: str | None = None,
    derive: bool | None = None,
    *,
    config: RunConfig | None = None,
    max_memory: int | str | None = None,
    **overrides: Any,
) -> ExperimentResult:
    """Run experiment ``name``; keyword overrides replace fields of its configuration.

    ``robot``, ``ee`` and ``derive`` as :func:`config`: on any robot but the PPP (or the
    experiment's own) the set-up is derived from the robot and recorded in the result's
    ``setup`` (``NAME.json``). ``config``: the configuration :func:`config` gave for the same
    ``name``, ``robot`` and ``ee`` (then no override: it is run as it is, not built again).
    ``max_memory`` [B] (or ``"4G"``) bounds the run's estimated memory, default 2 GiB
    (:mod:`ppp_pin.resources`).

    Raises:
        ExperimentError: an unknown name or an invalid override (the message lists the valid
            ones), a robot the experiment's family does not fit (the message says why and
            which robots do), or a run too big for ``max_memory``.
    """
    spec = get(name)
    if config is None:
        chosen, loaded = _chosen(name, robot, ee, derive, overrides)
    elif overrides:
        raise ExperimentError(f"run({spec.name!r}, config=...) takes no overrides: "
                              "config(name, ..., **overrides) sets them")
    else:
        named = config.robot or config.home  # the robot the configuration is for
        agrees = {
            "robot": robot is None or (isinstance(robot, Robot) and is_derived(config))
            or str(getattr(robot, "name", None) or os.fspath(robot))
            == str(getattr(named, "name", named)),
            "ee": ee is None or ee == config.ee,
            "derive": derive is None or derive == is_derived(config),
        }
        ignored = [key for key, same in agrees.items() if not same]
        if ignored:
            raise ExperimentError(
                f"run({spec.name!r}, config=...) takes no {', '.join(ignored)} other than the "
                "configuration's: it names its robot (config(name, robot=..., ee=...) sets it)"
            )
        chosen = config
        loaded = None if not is_derived(config) else (
            robot if isinstance(robot, Robot) else robot_of(config))
    resources.check_run(name, chosen, max_memory, logged_columns)
    # the report's set-up through its spec; a derived one by its family's runner on the robot
    result = spec.run(chosen) if loaded is None else chosen.run(spec, loaded)
    _check_sampled_loop(result, loaded)
    return result


def _check_sampled_loop(result: ExperimentResult, robot: Robot | None) -> None:
    """A run that reached its end stops under ``"stop"``: the verdict of
    :func:`ppp_pin.envelope.check_sampled_loop` from the analysis of the very configuration
    it ran with (``result.config``, on ``robot`` for a derived set-up) at its dt (an
    experiment the analysis does not cover, or cannot linearise, has no such evidence)."""
    sim = result.sim
    if sim.settings.joint_limits != "stop" or not sim.limit_events:
        return
    from ppp_pin import theory
    from ppp_pin.errors import PppPinError
    from ppp_pin.sim import envelope

    try:
        with np.errstate(all="ignore"):
            loop = theory.config_loop(result.config, robot, result.name)
            found = theory.analyze_loop(loop, result.name)
    except (PppPinError, ValueError, ArithmeticError, np.linalg.LinAlgError):
        return
    envelope.check_sampled_loop(loop.robot, sim, found.spectral_radius, found.max_stable_dt)

