"""Your own experiment: a robot, a law (or a controller), a reference, an optional environment
and the simulation settings, run into the same :class:`~ppp_pin.experiments.ExperimentResult`
the catalogue's experiments give.

>>> from ppp_pin import Experiment
>>> def pd(state, reference, Kp=400.0, Kd=40.0):   # doctest: +SKIP
...     return Kp * (reference.q - state.q) - Kd * state.dq + state.g
>>> result = Experiment(name="my_pd", robot="rrp", law=pd, reference=[0.3, -0.2, 0.1]).run()
>>> result.save("out/")                                                  # doctest: +SKIP

Whatever is built from it gets what the catalogue gets: ``save`` (npz, json and the scope of
the signals it has), the viewer (:func:`ppp_pin.viewer.export_experiment_html`),
:func:`ppp_pin.analysis.analyze` (for a ``law``: the closed loop linearised with the law's
Jacobian by finite differences), :func:`ppp_pin.sweep.sweep` over its fields and a section of
the report page (:func:`ppp_pin.report.build_report`); each takes the experiment where it
takes a catalogue name. Its fields (what ``--set KEY=VALUE`` and a sweep set) are the
simulation settings, ``q0``, ``reference`` (a set point) and the keyword parameters of a law
function (``Kp``, ``Kd`` above); the command line reads them from a Python file of the user's
that defines one or more experiments (:func:`load`).
"""

from __future__ import annotations

import dataclasses
import inspect
import os
import traceback
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ppp_pin.errors import ExperimentError, ExperimentFileError, InvalidArgumentError, PppPinError
from ppp_pin.experiments.configuration import (
    ExperimentSpec,
    RunConfig,
    apply_overrides,
    check_start,
)
from ppp_pin.experiments.result import ExperimentResult, result_of
from ppp_pin.sim import simulate

__all__ = ["Experiment", "ExperimentFileError", "load"]


class _Law:
    """A law function ``function(state, reference, **params) -> tau`` as a law object: what
    :class:`~ppp_pin.control.joint.JointTracking` binds to the reference and what the
    closed-loop analysis linearises (by finite differences: it has no
    ``torque_derivatives``)."""

    def __init__(self, function: Callable[..., Any], params: Mapping[str, Any], model: Any):
        self.function, self.params, self.model = function, dict(params), model

    def torque(self, state: Any, reference: Any) -> np.ndarray:
        return np.asarray(self.function(state, reference, **self.params), dtype=float)

    def gains(self) -> dict[str, Any]:
        return {"law": getattr(self.function, "__qualname__", repr(self.function)),
                **self.params}


def _numbers(name: str, value: Any) -> tuple[float, ...]:
    """``value`` (numbers, or their text ``"0.1,0.2"`` from the command line) as floats."""
    if isinstance(value, str):
        value = value.strip("[]() ").split(",") if value.strip("[]() ") else []
    try:
        return tuple(float(v) for v in np.asarray(value, dtype=float).reshape(-1))
    except (TypeError, ValueError) as exc:
        raise InvalidArgumentError(f"{name} must be numbers [m or rad], got {value!r}") from exc


def _parameters(function: Any) -> dict[str, Any]:
    """The keyword parameters of a law function after ``(state, reference)``, with defaults."""
    if hasattr(function, "torque") or not callable(function):
        return {}
    try:
        signature = inspect.signature(function)
    except (TypeError, ValueError):
        return {}
    return {
        name: p.default
        for name, p in list(signature.parameters.items())[2:]
        if p.default is not inspect.Parameter.empty
    }


@dataclass(frozen=True, kw_only=True)
class Experiment(RunConfig):
    """An experiment of your own (module docstring).

    Attributes:
        name: its name: the result files are ``NAME.npz``, ``NAME.json``, ``NAME.png``.
        law: ``law(state, reference, **params) -> tau`` [N or N m] (nv,), with ``state`` the
            :class:`~ppp_pin.state.RobotState` (``q``, ``dq``, ``g``, ``B``, ``J_P``, ``h_e``
            ...) and ``reference`` the :class:`~ppp_pin.control.references.JointReference`
            (``q``, ``dq``, ``ddq``) of ``reference`` at t; or a law object with
            ``torque(state, reference)`` (a law of :mod:`ppp_pin.control`).
        controller: instead of ``law``: what :func:`ppp_pin.sim.simulate` takes, a
            :class:`~ppp_pin.control.controller.Controller` or ``f(t, q, dq, h_e)`` (no
            closed-loop analysis: it has its own time and state).
        reference: q_d(t) for ``law``: a :class:`~ppp_pin.trajectory.Trajectory`, or nv
            numbers [m or rad] (a set point).
        robot: a built-in robot name, a URDF or robot-card path (``--robot``).
        ee: its end-effector frame (``--ee``; None: the robot's own).
        environment: an :class:`~ppp_pin.environment.ElasticPlane`, or None (free motion).
        q0: the start configuration [m or rad] (nv,); empty: zero.
        params: values of the law function's keyword parameters (its defaults otherwise).
        title: one line for the scope and the report page.
        duration, dt, integrator, joint_limits, torque_limit: the simulation settings
            (:class:`~ppp_pin.experiments.RunConfig`; torque_limit None: the URDF's efforts).
    """

    name: str
    law: Any = None
    controller: Any = None
    reference: Any = None
    robot: str = "ppp"
    ee: str | None = None
    environment: Any = None
    q0: tuple[float, ...] = ()
    params: Mapping[str, Any] = field(default_factory=dict)
    title: str = ""
    source: tuple[str, str] | None = field(default=None, compare=False, repr=False)

    def __post_init__(self) -> None:
        super().__post_init__()
        if not isinstance(self.name, str) or not self.name.isidentifier():
            raise InvalidArgumentError(
                f"an experiment's name must be a word (letters, digits, _), got {self.name!r}"
            )
        from ppp_pin.experiments import REGISTRY

        if self.name in REGISTRY:
            raise InvalidArgumentError(
                f"{self.name!r} is the name of a catalogue experiment (ppp-pin list); name "
                "your own otherwise, so that their result files stay apart"
            )
        if (self.law is None) == (self.controller is None):
            raise InvalidArgumentError(
                f"experiment {self.name!r} needs one of law= (law(state, reference, ...) -> tau "
                "with reference=) or controller= (a Controller or f(t, q, dq, h_e))"
            )
        if self.law is not None and not (callable(self.law) or hasattr(self.law, "torque")):
            raise InvalidArgumentError(
                f"experiment {self.name!r}: law must be a function law(state, reference, ...) "
                f"or have torque(state, reference), got {self.law!r}"
            )
        if self.law is not None and self.reference is None:
            raise InvalidArgumentError(
                f"experiment {self.name!r}: law= needs reference= (a Trajectory or a set point)"
            )
        if self.controller is not None and self.reference is not None:
            raise InvalidArgumentError(
                f"experiment {self.name!r}: a controller= keeps its own reference; reference= "
                "goes with law= (law(state, reference, ...) -> tau)"
            )
        unknown = sorted(set(self.params) - set(_parameters(self.law)))
        if unknown:
            raise InvalidArgumentError(
                f"experiment {self.name!r}: params {unknown} are not keyword parameters of its "
                f"law; its parameters: {sorted(_parameters(self.law))}"
            )
        object.__setattr__(self, "q0", _numbers("q0", self.q0))
        if not callable(self.reference) and self.reference is not None:
            object.__setattr__(self, "reference", _numbers("reference", self.reference))

    # --- its fields ---

    def settable(self) -> dict[str, Any]:
        """The fields ``--set`` and a sweep may set, with their values: the simulation
        settings, ``q0``, ``reference`` (with a law) and the law function's keyword
        parameters."""
        settings = [f.name for f in dataclasses.fields(RunConfig) if not f.metadata.get("derived")]
        names = [*settings, "q0", *(["reference"] if self.law is not None else [])]
        fields = {name: getattr(self, name) for name in names}
        fields.update({**_parameters(self.law), **self.params})
        return fields

    def with_fields(self, **changes: Any) -> Experiment:
        """This experiment with ``changes`` (settable fields, ``robot`` or ``ee``) replaced."""
        if not changes:
            return self
        laws = _parameters(self.law)
        params = {**self.params, **{k: v for k, v in changes.items() if k in laws}}
        others = {k: v for k, v in changes.items() if k not in laws}
        return dataclasses.replace(self, params=params, **others)

    def configured(self, **overrides: Any) -> Experiment:
        """:meth:`with_fields` of ``overrides`` as the command line gives them (strings are
        read as the fields' types), refusing unknown keys (:func:`apply_overrides`)."""
        if not overrides:
            return self
        return apply_overrides(self, overrides, self.name, self.with_fields)  # type: ignore[return-value]

    def to_dict(self) -> dict[str, Any]:
        """What ``NAME.json`` records as ``config``: the settable fields and the robot."""
        return {"robot": getattr(self.robot, "name", self.robot), "ee": self.ee,
                **self.settable()}

    @property
    def home(self) -> str:
        """The robot it is written for (its ``robot``'s name)."""
        return str(getattr(self.robot, "name", self.robot))

    @property
    def spec(self) -> ExperimentSpec:
        """The experiment as the catalogue's :class:`ExperimentSpec` (section 0, no figure)."""
        return ExperimentSpec(self.name, 0, (), self.title or f"{self.name} (your own)",
                              self.with_fields)

    # --- running ---

    def run(self, spec: ExperimentSpec | None = None, robot: Any = None) -> ExperimentResult:
        """Simulate it: the :class:`~ppp_pin.experiments.ExperimentResult` of the catalogue,
        on ``robot`` (a :class:`~ppp_pin.robot.Robot` or what ``robot=`` takes; None: its
        own), named by ``spec`` (None: its own :attr:`spec`), as every family's runner
        (:meth:`RunConfig.run`) is called."""
        from ppp_pin.robot.catalog import resolve_robot

        config = self if robot is None else self.with_fields(robot=robot)
        robot = resolve_robot(config.robot, ee=self.ee)
        q0 = check_start("q0", self.q0, robot) if self.q0 else np.zeros(robot.nq)
        controller, gains = config._controller(robot)
        try:
            sim = simulate(robot, controller, q0, settings=self, environment=self.environment)
        except PppPinError:
            raise
        except Exception as exc:  # the law or controller of a file of one's own raised
            if self.source is None:
                raise
            raise raised_in(self.source[0], exc) from exc
        metrics = {}
        if "q_d" in sim.signals:
            error = sim.signals["q_d"] - sim.q
            metrics = {"final_error": error[-1],
                       "rms_tracking_error": np.sqrt(np.mean(error**2, axis=0))}
        return result_of(sim, spec or self.spec, config=config, controller=gains, metrics=metrics)

    def _controller(self, robot: Any) -> tuple[Any, dict[str, Any]]:
        from ppp_pin.control.joint import JointTracking

        if self.controller is not None:
            name = getattr(self.controller, "__qualname__", type(self.controller).__name__)
            return self.controller, {"law": name}
        law = self._law(robot)
        return JointTracking(law=law, reference=self._reference(robot)), law.gains()

    def _law(self, robot: Any) -> Any:
        if hasattr(self.law, "torque"):
            return self.law
        return _Law(self.law, {**_parameters(self.law), **self.params}, robot)

    def _reference(self, robot: Any) -> Any:
        from ppp_pin.trajectory import Constant

        reference = self.reference
        if isinstance(reference, tuple):
            if len(reference) != robot.nv:
                raise ExperimentError(
                    f"reference must be {robot.nv} numbers (one per joint of {robot.name!r}: "
                    f"{', '.join(robot.joint_names)}), got {list(reference)}"
                )
            return Constant(reference)
        return reference

    def loop(self, robot: Any = None) -> Any:
        """The :class:`~ppp_pin.analysis.ClosedLoop` of the law at the reference's final set
        point, on ``robot`` (None: its own); :func:`ppp_pin.theory.config_loop` adds the
        simulation settings and linearises it (the law's Jacobian by finite differences)."""
        from ppp_pin.robot.catalog import resolve_robot
        from ppp_pin.theory.loop import ClosedLoop

        if self.law is None:
            raise InvalidArgumentError(
                f"no closed-loop analysis of {self.name!r}: it is given a controller, which "
                "has its own time and state; give law= and reference= to analyse it"
            )
        robot = resolve_robot(self.robot if robot is None else robot, ee=self.ee)
        reference = self._reference(robot)
        set_point = np.asarray(reference(self.duration)[0], dtype=float)
        moving = not np.allclose(reference(0.0)[0], set_point)
        q0 = check_start("q0", self.q0, robot) if self.q0 else np.zeros(robot.nq)
        return ClosedLoop(
            robot=robot, law=self._law(robot), set_point=set_point, q_start=q0,
            environment=self.environment,
            time_varying="the reference moves: the loop is its final set point's" if moving
            else None,
        )

    @property
    def command_name(self) -> str:
        """How the command line names it: ``FILE.py:NAME`` where it was read from a file."""
        return self.name if self.source is None else f"{self.source[0]}:{self.name}"

    def __reduce_ex__(self, protocol: Any) -> Any:
        """Pickled by its file where it was read from one (:func:`load`), with its fields: a
        worker process of a sweep reads the file again, so the user's functions need not be
        importable."""
        if self.source is None:
            return super().__reduce_ex__(protocol)
        fields = {**self.settable(), "robot": self.robot, "ee": self.ee}
        return _from_file, (*self.source, fields)


# --- a file of experiments -----------------------------------------------------------------


def _from_file(path: str, name: str, fields: Mapping[str, Any]) -> Experiment:
    return next(e for e in load(path) if e.name == name).with_fields(**fields)


def raised_in(path: str | os.PathLike[str], exc: Exception) -> ExperimentFileError:
    """The one-line error of ``exc``, raised by the code of the experiments' file ``path``:
    the file, the line of it the exception came from, its type and message (exit status 1)."""
    file = Path(path).expanduser().resolve()
    line = exc.lineno if isinstance(exc, SyntaxError) else next(
        (f.lineno for f in reversed(traceback.extract_tb(exc.__traceback__))
         if Path(f.filename).resolve() == file), "?")
    text = " ".join(str(exc.msg if isinstance(exc, SyntaxError) else exc).split())
    return ExperimentFileError(f"{path}, line {line}: {type(exc).__name__}: {text}", 1)


def load(path: str | os.PathLike[str]) -> list[Experiment]:
    """The experiments a Python file defines (its module-level :class:`Experiment` values, in
    their order), each remembering its file (a worker process reads the file again).

    Raises:
        ExperimentFileError: one line naming the file and the line: the file is missing or
            defines none (exit status 2), or raises (exit status 1).
    """
    import importlib.util
    import sys

    file = Path(path).expanduser().resolve()
    if not file.is_file():
        raise ExperimentFileError(f"{path}: no such Python file of experiments", 2)
    module_name = f"ppp_pin_user_{file.stem}_{abs(hash(str(file))):x}"
    module_spec = importlib.util.spec_from_file_location(module_name, file)
    module = importlib.util.module_from_spec(module_spec)  # type: ignore[arg-type]
    sys.modules[module_name] = module
    try:
        module_spec.loader.exec_module(module)  # type: ignore[union-attr]
    except Exception as exc:
        del sys.modules[module_name]
        raise raised_in(path, exc) from exc
    found = [value for value in vars(module).values() if isinstance(value, Experiment)]
    if not found:
        lines = len(file.read_text(encoding="utf-8", errors="replace").splitlines())
        raise ExperimentFileError(
            f"{path}, line {lines} (its end): defines no experiment (a module-level "
            "ppp_pin.Experiment(name=..., law=..., reference=...))", 2
        )
    return [dataclasses.replace(e, source=(str(file), e.name)) for e in found]
