"""The experiment's specification, its configuration and its result object with saving."""

from __future__ import annotations

import contextlib
import dataclasses
import json
import os
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ppp_pin._files import publish, temporary_beside
from ppp_pin.errors import ExperimentError, ResultFileError
from ppp_pin.sim import INTEGRATORS, JOINT_LIMIT_POLICIES, SimulationResult


@dataclass(frozen=True)
class ExperimentSpec:
    """Name, report section, report figures, implementing module and a one-line title."""

    name: str
    section: int
    figures: tuple[int, ...]
    module: str
    title: str


@dataclass(frozen=True)
class RunConfig:
    """Simulation settings every experiment shares; experiments subclass it with their own.

    Attributes:
        duration: simulated time [s].
        dt: fixed step [s].
        integrator: ``"euler"`` or ``"rk4"``.
        joint_limits: ``"stop"``, ``"record"`` or ``"error"`` (see :mod:`ppp_pin.sim`).
        torque_limit: saturation [N or N m]; the report saturates at ±50. None saturates
            each joint at its URDF effort limit (the arms of :mod:`ppp_pin.experiments.arms`).
    """

    duration: float = 5.0
    dt: float = 1e-3
    integrator: str = "euler"
    joint_limits: str = "stop"
    torque_limit: float | None = 50.0

    def __post_init__(self) -> None:
        for key in ("duration", "dt", "torque_limit"):
            value = getattr(self, key)
            if key == "torque_limit" and value is None:
                continue
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise ValueError(f"{key} must be a number, got {value!r}")
            if not np.isfinite(value) or value <= 0:
                raise ValueError(f"{key} must be a finite number > 0, got {value!r}")
        if self.dt > self.duration:
            raise ValueError(f"dt = {self.dt} must not exceed duration = {self.duration}")
        if self.integrator not in INTEGRATORS:
            raise ValueError(f"integrator must be one of {INTEGRATORS}, got {self.integrator!r}")
        if self.joint_limits not in JOINT_LIMIT_POLICIES:
            raise ValueError(
                f"joint_limits must be one of {JOINT_LIMIT_POLICIES}, got {self.joint_limits!r}"
            )

    def sim_kwargs(self) -> dict[str, Any]:
        """Keyword arguments for :func:`ppp_pin.sim.simulate`."""
        return {
            "duration": self.duration,
            "dt": self.dt,
            "integrator": self.integrator,
            "joint_limits": self.joint_limits,
            "torque_limit": self.torque_limit,
        }


def _coerce(value: Any, default: Any) -> Any:
    """Coerce an override (maybe a string from the command line) to the default's type."""
    if isinstance(value, str) and not isinstance(default, str):
        with contextlib.suppress(json.JSONDecodeError):
            value = json.loads(value)
    if isinstance(default, bool):
        if isinstance(value, bool):
            return value
        raise ValueError(f"expected true or false, got {value!r}")
    if isinstance(default, float) and isinstance(value, int) and not isinstance(value, bool):
        return float(value)
    if isinstance(default, tuple):
        if isinstance(value, (list, tuple, np.ndarray)):
            return tuple(
                tuple(row) if isinstance(row, (list, np.ndarray)) else row for row in value
            )
        return value
    return value


def apply_overrides(config: RunConfig, overrides: Mapping[str, Any], name: str) -> RunConfig:
    """``config`` with ``overrides`` replacing its fields; bad keys or values raise."""
    valid = {f.name: f for f in dataclasses.fields(config)}
    unknown = sorted(set(overrides) - set(valid))
    if unknown:
        raise ExperimentError(
            f"unknown override(s) {unknown} for experiment {name!r}; valid: {sorted(valid)}"
        )
    changes = {}
    for key, value in overrides.items():
        try:
            changes[key] = _coerce(value, getattr(config, key))
        except ValueError as exc:
            raise ExperimentError(f"override {key}={value!r} for {name!r}: {exc}") from exc
    try:
        return dataclasses.replace(config, **changes)
    except (ValueError, TypeError) as exc:
        raise ExperimentError(f"invalid override for {name!r}: {exc}") from exc


def _jsonable(value: Any) -> Any:
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, (np.floating, np.integer, np.bool_)):
        return value.item()
    if isinstance(value, Mapping):
        return {str(k): _jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_jsonable(v) for v in value]
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return _jsonable(dataclasses.asdict(value))
    if isinstance(value, float) and not np.isfinite(value):
        return None if np.isnan(value) else ("inf" if value > 0 else "-inf")
    return value


@dataclass(frozen=True, eq=False)
class ExperimentResult:
    """One experiment's run: the simulation arrays and everything that made them.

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

    @property
    def name(self) -> str:
        return self.spec.name

    def npz_arrays(self) -> dict[str, np.ndarray]:
        """Every array written to ``NAME.npz`` (INTERFACE.md), SI units, base frame."""
        out = {
            "t": self.sim.t,
            "q": self.sim.q,
            "dq": self.sim.dq,
            "tau": self.sim.tau,
            "tau_command": self.sim.tau_command,
            "x": self.sim.x,
            "h_e": self.sim.h_e,
        }
        out.update({key: np.asarray(value) for key, value in self.sim.signals.items()})
        out.update({key: np.asarray(value) for key, value in self.arrays.items()})
        return out

    def summary(self) -> dict[str, Any]:
        """The content of ``NAME.json``."""
        sim = self.sim
        metrics = dict(self.metrics)
        metrics.setdefault("peak_abs_tau", np.max(np.abs(sim.tau), axis=0))
        metrics.setdefault("saturation_fraction", sim.saturation_fraction)
        return _jsonable(
            {
                "name": self.spec.name,
                "title": self.spec.title,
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
                "config": dataclasses.asdict(self.config),
            }
        )

    def save(self, out_dir: str | os.PathLike[str], plot: bool = True) -> dict[str, Path]:
        """Write ``NAME.npz``, ``NAME.json`` and (``plot``) ``NAME.png`` into ``out_dir``.

        Files are written to temporary names and renamed only when all of them are complete,
        so a failure never leaves a half-written result.

        Raises:
            ResultFileError: ``out_dir`` cannot be created or written.
        """
        directory = Path(out_dir)
        try:
            directory.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise ResultFileError(f"cannot create output directory {directory}: {exc}") from exc
        if not os.access(directory, os.W_OK):
            raise ResultFileError(f"output directory {directory} is not writable")
        targets = {"npz": directory / f"{self.name}.npz", "json": directory / f"{self.name}.json"}
        if plot:
            targets["png"] = directory / f"{self.name}.png"
        temporaries: dict[str, Path] = {}
        try:
            for kind, target in targets.items():
                temporaries[kind] = temporary_beside(target)
            with open(temporaries["npz"], "wb") as stream:
                np.savez(stream, **self.npz_arrays())
            temporaries["json"].write_text(json.dumps(self.summary(), indent=2) + "\n")
            if plot:
                from ppp_pin import plotting

                plotting.save_scope(self, temporaries["png"])
            for kind, target in targets.items():
                publish(temporaries.pop(kind), target)
        except OSError as exc:
            raise ResultFileError(
                f"cannot write results of {self.name} to {directory}: {exc}"
            ) from exc
        finally:
            for path in temporaries.values():
                path.unlink(missing_ok=True)
        return targets
