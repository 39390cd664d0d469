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
"""

from __future__ import annotations

from typing import Any

from ppp_pin import resources
from ppp_pin.errors import ExperimentError
from ppp_pin.experiments import adaptive, arms, interaction, joint, operational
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


def get(name: str) -> ExperimentSpec:
    """The specification of ``name``; raises :class:`ExperimentError` listing valid names."""
    spec = REGISTRY.get(name) if isinstance(name, str) else None
    if spec is None:
        raise ExperimentError(f"unknown experiment {name!r}; valid names: {', '.join(names())}")
    return spec


def config(name: str, **overrides: Any) -> RunConfig:
    """The configuration experiment ``name`` runs with (report defaults plus ``overrides``)."""
    return apply_overrides(get(name).config(), overrides, name)


def run(name: str, *, max_memory: int | str | None = None, **overrides: Any) -> ExperimentResult:
    """Run experiment ``name``; keyword overrides replace fields of its configuration.

    ``max_memory`` [B] (or ``"4G"``) bounds the run's estimated memory, default 2 GiB
    (:mod:`ppp_pin.resources`).

    Raises:
        ExperimentError: an unknown name or an invalid override (the message lists the valid
            ones), or a run too big for ``max_memory``.
    """
    spec = get(name)
    config = apply_overrides(spec.config(), overrides, name)
    resources.check_run(name, config, max_memory)
    return spec.run(config)
