"""An experiment's run: :class:`ExperimentResult` (the simulation arrays and everything that
made them, its files and how it shows itself), :func:`result_of` (a bare simulation as one),
its title on another robot and its saturation notes."""

from __future__ import annotations

import dataclasses
import os
import re
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from ppp_pin._files import save_result
from ppp_pin.experiments.configuration import ExperimentSpec, RunConfig
from ppp_pin.jsonable import jsonable
from ppp_pin.robot import Robot
from ppp_pin.sim import SimulationResult, envelope

if TYPE_CHECKING:
    import pandas as pd
    from matplotlib.figure import Figure

__all__ = [
    "ExperimentResult", "derived_title", "on_robot", "result_of", "robot_load", "saturation_notes"
]


def on_robot(config: RunConfig, robot: Robot) -> dict[str, Any]:
    """The :class:`ExperimentResult` fields of a derived run (``robot_load``, ``setup``), or
    nothing for the report's set-up."""
    if not config.robot:
        return {}
    return {"robot_load": robot_load(robot), "setup": dict(config.setup)}


def robot_load(robot: Robot) -> dict[str, Any]:
    """The keyword arguments of :func:`ppp_pin.robot.load_robot` that rebuild ``robot``."""
    return {
        "urdf": str(robot.urdf),
        "ee_frame": robot.ee_frame,
        "locked_joints": list(robot.locked_joints),
        "package_dirs": list(robot.package_dirs),
    }


#: How a catalogue title names the robot it was written for (read "of R" on robot R).
_OWN_ROBOT = re.compile(r"of (the PPP|a 1-DoF link under gravity)")


def derived_title(title: str, robot: str) -> str:
    """Catalogue ``title`` for its set-up derived for ``robot`` (a label: ``"rrp"``, a path):
    the home robot's own numbers ("(rest 0.4 m)") and "(beyond the report)" dropped, the robot
    it names ("of the PPP", "of a 1-DoF link under gravity") read "of R", else "... on R".
    So ``adaptive_1dof`` and ``adaptive_ppp``, one derived set-up on any robot, both read
    "Slotine-Li adaptive control of R"."""
    title = re.sub(r" \((rest [^)]*|beyond the report)\)", "", title)
    named = _OWN_ROBOT.sub(f"of {robot}", title)
    return named if named != title else f"{title} on {robot}"


def saturation_notes(sim: SimulationResult) -> list[str]:
    """What the saturation did, joint by joint (nothing when the law never asked too much),
    and which joints have no effort limit in the URDF (effort 0 or none given: no saturation)."""
    notes = []
    if sim.settings.torque_limit is None:
        free = [name for name, limit in zip(sim.joint_names, sim.torque_limit) if limit == np.inf]
        if free:
            notes.append(
                f"no effort limit in the URDF for {', '.join(free)} (effort 0 or none given): "
                "those joints are not saturated"
            )
    if not sim.saturated:
        return notes
    over = np.abs(sim.tau_command) > sim.torque_limit + 1e-12
    for j, name in enumerate(sim.joint_names):
        if over[:, j].any():
            peak = float(np.max(np.abs(sim.tau_command[:, j])))
            notes.append(
                f"saturation: the law asked for up to {peak:.3g} on joint {name}; the applied "
                f"torque was clipped at ±{sim.torque_limit[j]:g} over "
                f"{100.0 * over[:, j].mean():.1f}% of the samples"
            )
    return notes


@dataclass(frozen=True, eq=False)
class ExperimentResult:
    """One experiment's run: the simulation arrays and everything that made them. It shows
    itself: :meth:`plot`, :meth:`to_pandas` and, in Jupyter, its summary, scope and 3D motion.

    Attributes:
        spec: name, report section and figures.
        robot: the robot's name.
        sim: the :class:`~ppp_pin.sim.SimulationResult`.
        controller: ``{"law": ..., <gain>: matrix, ...}`` in the report's notation.
        config: the experiment's configuration (report values plus overrides).
        environment: the contact plane's parameters, or None.
        model_mismatch: how the law's model differs from the plant, or None.
        metrics: final error, RMS tracking error, peak |τ|, steady force, ...
        notes: what the reader should know (joint-limit decisions, saturation, variants).
        arrays: extra arrays for the npz beyond the simulation's (e.g. ``theta`` (p,)).
        robot_load: keyword arguments of :func:`ppp_pin.robot.load_robot` that rebuild the
            simulated robot (``urdf``, ``ee_frame``, ``locked_joints``); None for the
            packaged PPP, ``load_robot()``.
        setup: for a set-up derived from the robot (:mod:`ppp_pin.experiments.derived`), the
            rule's numbers (written to ``NAME.json`` as ``"setup"``); None for the report's.
    """

    spec: ExperimentSpec
    robot: str
    sim: SimulationResult
    controller: Mapping[str, Any]
    config: RunConfig
    environment: Mapping[str, Any] | None = None
    model_mismatch: Mapping[str, Any] | None = None
    metrics: Mapping[str, Any] = field(default_factory=dict)
    notes: tuple[str, ...] = ()
    arrays: Mapping[str, np.ndarray] = field(default_factory=dict)
    robot_load: Mapping[str, Any] | None = None
    setup: Mapping[str, Any] | None = None

    @property
    def name(self) -> str:
        return self.spec.name

    @property
    def title(self) -> str:
        """The one-line title of the run: the experiment's, and for a set-up derived for
        another robot that robot's (:func:`derived_title`)."""
        if self.setup is None:
            return self.spec.title
        return derived_title(self.spec.title, str(self.setup.get("robot", self.robot)))

    def npz_arrays(self) -> dict[str, np.ndarray]:
        """Every array written to ``NAME.npz`` (INTERFACE.md), SI units, base frame."""
        out = self.sim.logged_arrays()
        out.update({key: np.asarray(value) for key, value in self.arrays.items()})
        return out

    def summary(self) -> dict[str, Any]:
        """The content of ``NAME.json``.

        Plain JSON (``json.dumps(..., allow_nan=False)`` accepts it): a NaN is written as
        ``null`` and ±∞ as the strings ``"inf"`` and ``"-inf"``.
        """
        sim = self.sim
        metrics = dict(self.metrics)
        metrics.setdefault("peak_abs_tau", np.max(np.abs(sim.tau), axis=0))
        metrics.setdefault("saturation_fraction", sim.saturation_fraction)
        metrics.setdefault("settled", envelope.settled(sim))
        derived = {} if self.setup is None else {"setup": dict(self.setup)}
        return jsonable(
            {
                "name": self.spec.name,
                "title": self.title,
                "section": self.spec.section,
                "figures": list(self.spec.figures),
                "robot": self.robot,
                "robot_load": None if self.robot_load is None else dict(self.robot_load),
                "dt": sim.settings.dt,
                "duration": sim.settings.duration,
                "integrator": sim.settings.integrator,
                "torque_limit": sim.torque_limit,
                "joint_limits": sim.settings.joint_limits,
                "controller": dict(self.controller),
                "environment": None if self.environment is None else dict(self.environment),
                "model_mismatch": None
                if self.model_mismatch is None
                else dict(self.model_mismatch),
                "metrics": metrics,
                "saturated": sim.saturated,
                "limit_events": [event.to_dict() for event in sim.limit_events],
                "notes": list(self.notes),
                "config": self.config.to_dict(),
                **derived,
            }
        )

    def save(self, out_dir: str | os.PathLike[str], plot: bool = True) -> dict[str, Path]:
        """Write ``NAME.npz``, ``NAME.json`` and (``plot``) ``NAME.png`` into ``out_dir``, as one
        set: all of them or, on a failure, the files that were there before (see
        :func:`ppp_pin._files.save_result`: staging, locking, run id, a stale PNG removed).

        Raises:
            ResultFileError: ``out_dir`` cannot be created or written.
        """
        from ppp_pin import plotting

        scope = (lambda path: plotting.save_scope(self, path)) if plot else None
        return save_result(self, out_dir, scope)

    def plot(self) -> Figure:
        """The scope of the run, the figure ``NAME.png`` holds (:func:`ppp_pin.display.plot`)."""
        from ppp_pin import display

        return display.plot(self)

    def to_pandas(self) -> pd.DataFrame:
        """The ``NAME.npz`` arrays as a table: one row per sample, one column per component,
        named with its unit (:func:`ppp_pin.display.to_pandas`; needs the ``notebooks`` extra's
        pandas)."""
        from ppp_pin import display

        return display.to_pandas(self)

    def _repr_html_(self) -> str:
        """Jupyter's view: title, summary and theory lines, the scope and the 3D motion playing
        offline in the cell (:func:`ppp_pin.display.html`); the theory line is
        :func:`ppp_pin.theory.of_run`'s."""
        from ppp_pin import display, theory

        return display.html(self, theory.of_run(self).line())


def result_of(
    sim: SimulationResult, spec: ExperimentSpec | None = None, **fields: Any
) -> ExperimentResult:
    """``sim`` as an :class:`ExperimentResult` (``spec`` None: a bare simulation of
    :func:`ppp_pin.sim.simulate`, named ``simulate``), with its saturation notes; ``fields``:
    the result's other fields (``config``, ``controller``, ``metrics``...)."""
    robot = sim.robot
    if spec is None:
        settings = sim.settings
        title = (f"simulation{'' if robot is None else f' of {robot.name}'}: "
                 f"{settings.duration:g} s, dt = {settings.dt:g} s, {settings.integrator}")
        spec = ExperimentSpec("simulate", 0, (), title, RunConfig)
    fields.setdefault("config", RunConfig(**dataclasses.asdict(sim.settings)))
    fields.setdefault("controller", {})
    environment = sim.environment
    return ExperimentResult(
        spec=spec, robot="" if robot is None else robot.name, sim=sim,
        environment=None if environment is None else dataclasses.asdict(environment),
        notes=tuple(saturation_notes(sim)), robot_load=None if robot is None else robot_load(robot),
        **fields,
    )
