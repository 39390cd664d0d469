"""The report's control experiments, by name, in report order.

>>> from ppp_pin import experiments
>>> experiments.names()[:2]
('joint_pd_gravity', 'joint_pd_no_gravity')
>>> result = experiments.run("joint_pd_gravity", duration=2.0)   # doctest: +SKIP
>>> result.save("out/")                                          # doctest: +SKIP

Each experiment is a frozen configuration (gains, reference, environment, simulation
settings) with the report's values as defaults; keyword overrides replace fields of it.
"""

from __future__ import annotations

import importlib
from typing import Any

from ppp_pin import resources
from ppp_pin.errors import ExperimentError
from ppp_pin.experiments._base import (
    ExperimentResult,
    ExperimentSpec,
    RunConfig,
    apply_overrides,
)

__all__ = [
    "ExperimentResult",
    "ExperimentSpec",
    "RunConfig",
    "apply_overrides",
    "config",
    "get",
    "names",
    "run",
    "specs",
]

_JOINT = "ppp_pin.experiments.joint"
_ADAPTIVE = "ppp_pin.experiments.adaptive"
_OPERATIONAL = "ppp_pin.experiments.operational"
_INTERACTION = "ppp_pin.experiments.interaction"
_ARMS = "ppp_pin.experiments.arms"

_SPECS: tuple[ExperimentSpec, ...] = (
    ExperimentSpec("joint_pd_gravity", 6, (4,), _JOINT,
                   "Joint-space PD with gravity compensation"),
    ExperimentSpec("joint_pd_no_gravity", 6, (5,), _JOINT,
                   "Joint-space PD without gravity compensation"),
    ExperimentSpec("joint_pd_sine", 6, (6,), _JOINT,
                   "Joint-space PD with gravity compensation, sinusoidal reference"),
    ExperimentSpec("joint_inverse_dynamics", 7, (9,), _JOINT,
                   "Joint-space inverse dynamics, cubic-spline reference"),
    ExperimentSpec("joint_inverse_dynamics_mismatch", 7, (10,), _JOINT,
                   "Joint-space inverse dynamics with a mismatched model"),
    ExperimentSpec("adaptive_1dof", 8, (), _ADAPTIVE,
                   "Slotine-Li adaptive control of a 1-DoF link under gravity"),
    ExperimentSpec("adaptive_ppp", 8, (), _ADAPTIVE,
                   "Slotine-Li adaptive control of the PPP (beyond the report)"),
    ExperimentSpec("operational_pd_gravity", 9, (), _OPERATIONAL,
                   "Operational-space PD with gravity compensation"),
    ExperimentSpec("operational_pd_no_gravity", 9, (), _OPERATIONAL,
                   "Operational-space PD without gravity compensation"),
    ExperimentSpec("operational_inverse_dynamics", 10, (), _OPERATIONAL,
                   "Operational-space inverse dynamics, cubic-spline reference"),
    ExperimentSpec("compliance_free", 11, (18,), _INTERACTION,
                   "Compliance control, environment out of reach (rest 0.51 m)"),
    ExperimentSpec("compliance_contact", 11, (19,), _INTERACTION,
                   "Compliance control in contact (rest 0.4 m)"),
    ExperimentSpec("impedance_free", 12, (22,), _INTERACTION,
                   "Impedance control, free motion"),
    ExperimentSpec("impedance_contact", 12, (23,), _INTERACTION,
                   "Impedance control in contact"),
    ExperimentSpec("admittance_free", 13, (26,), _INTERACTION,
                   "Admittance control, free motion"),
    ExperimentSpec("admittance_contact", 13, (27,), _INTERACTION,
                   "Admittance control in contact"),
    ExperimentSpec("force_control", 14, (30, 31), _INTERACTION,
                   "Force control with inner position loop"),
    ExperimentSpec("parallel_force_position", 15, (34, 35), _INTERACTION,
                   "Parallel force/position control"),
    ExperimentSpec("ur5_joint_inverse_dynamics", 16, (), _ARMS,
                   "UR5: joint-space inverse dynamics (beyond the report)"),
    ExperimentSpec("ur5_operational_inverse_dynamics", 16, (), _ARMS,
                   "UR5: operational inverse dynamics, ZYZ pose task (beyond the report)"),
    ExperimentSpec("ur5_impedance_contact", 16, (), _ARMS,
                   "UR5: impedance control against a wall (beyond the report)"),
    ExperimentSpec("panda_operational_inverse_dynamics", 16, (), _ARMS,
                   "Panda: operational inverse dynamics, null-space posture (beyond the report)"),
    ExperimentSpec("panda_force_control", 16, (), _ARMS,
                   "Panda: force control with inner position loop on a table (beyond the report)"),
)


def specs() -> tuple[ExperimentSpec, ...]:
    """Every experiment's specification, in report order."""
    return _SPECS


def names() -> tuple[str, ...]:
    """Every experiment name, in report order."""
    return tuple(spec.name for spec in _SPECS)


def get(name: str) -> ExperimentSpec:
    """The specification of ``name``; raises :class:`ExperimentError` listing valid names."""
    for spec in _SPECS:
        if spec.name == name:
            return spec
    raise ExperimentError(f"unknown experiment {name!r}; valid names: {', '.join(names())}")


def config(name: str, **overrides: Any) -> RunConfig:
    """The configuration experiment ``name`` runs with (report defaults plus ``overrides``)."""
    spec = get(name)
    module = importlib.import_module(spec.module)
    return apply_overrides(module.default_config(name), overrides, name)


def run(name: str, *, max_memory: int | str | None = None, **overrides: Any) -> ExperimentResult:
    """Run experiment ``name``; keyword overrides replace fields of its configuration.

    ``max_memory`` [B] (or ``"4G"``) bounds the run's estimated memory, default 2 GiB
    (:mod:`ppp_pin.resources`).

    Raises:
        ExperimentError: an unknown name or an invalid override (the message lists the valid
            ones), or a run too big for ``max_memory``.
    """
    spec = get(name)
    module = importlib.import_module(spec.module)
    settings = config(name, **overrides)
    resources.check_run(name, settings, max_memory)
    return module.run(spec, settings)
