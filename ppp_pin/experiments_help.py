"""What each settable key of an experiment means: unit and meaning, for ``ppp-pin show``.

:func:`describe` lists every field of ``experiments.config(name)`` (the keys ``--set`` and the
keyword overrides of :func:`ppp_pin.experiments.run` accept) with its default, its unit and
its meaning, as the family declares them (:meth:`~ppp_pin.experiments.RunConfig.field_help`:
a gain K_P is a stiffness [N/m] in a PD law but a squared frequency [1/s²] in an
inverse-dynamics law, which multiplies it by the model's inertia); a joint quantity's unit
comes from the robot's joint types (m or rad, N/m or N m/rad).
"""

from __future__ import annotations

import dataclasses
import json
from dataclasses import dataclass
from typing import Any

from ppp_pin.errors import ExperimentError
from ppp_pin.jsonable import jsonable

__all__ = ["FieldHelp", "describe", "render"]

@dataclass(frozen=True)
class FieldHelp:
    """One settable key: its name, default (JSON text), unit and meaning."""

    name: str
    default: str
    unit: str
    meaning: str


def _json(value: Any) -> str:
    """A default as JSON text, by the package's one rule (:mod:`ppp_pin.jsonable`)."""
    return json.dumps(jsonable(value), default=repr)


def _unit(unit: str, joint_units: list[str]) -> str:
    """``unit`` itself, or for a joint quantity (:data:`_POSITION`, ...) its unit on each joint
    of the robot (one unit when they agree, else one per joint, comma-separated)."""
    from ppp_pin.robot import joint_quantity_units

    if not unit.startswith("joint "):
        return unit
    units = joint_quantity_units(joint_units, unit.removeprefix("joint "))
    return units[0] if len(set(units)) == 1 else ", ".join(units)


def describe(name: str, **robot: Any) -> list[FieldHelp]:
    """Every settable key of experiment ``name`` with its default, unit and meaning;
    ``robot=``, ``ee=`` as :func:`ppp_pin.experiments.config` (the defaults derived for it).
    A joint quantity's unit (a set point in m or rad, a gain in N/m or N m/rad) and the joint
    names come from the robot the experiment runs on (:func:`ppp_pin.experiments.robot_for`).

    Raises:
        ExperimentError: an unknown experiment (the message lists the valid names), or a
            robot its family does not fit.
    """
    from ppp_pin import experiments

    config = experiments.config(name, **robot)
    on = experiments.robot_for(name, config)
    declared = config.field_help()
    refused = config.refused_overrides()
    out = []
    fields = dataclasses.fields(config)  # a derived set-up's own fields last
    for field in sorted(fields, key=lambda f: bool(f.metadata.get("derived"))):
        if field.metadata.get("derived") and not config.robot:
            continue  # a field of a derived set-up only
        if field.name not in declared:
            raise KeyError(f"{type(config).__name__}.{field.name} has no unit and meaning")
        unit, meaning = declared[field.name]
        unit = _unit(unit, on.joint_units)
        meaning = meaning.replace("{joints}", ", ".join(on.joint_names))
        if field.name in refused:  # shown for what it is, with why it cannot be set
            meaning = f"{meaning} (not settable here: {refused[field.name]})"
        out.append(FieldHelp(field.name, _json(getattr(config, field.name)), unit, meaning))
    return out


def render(name: str, **robot: Any) -> str:
    """:func:`describe` as an aligned text table, headed by the experiment's title."""
    from ppp_pin import experiments
    from ppp_pin.plotting import LAST_REPORT_SECTION

    spec = experiments.get(name)
    rows = describe(name, **robot)
    title = experiments.title(name, robot=robot.get("robot"), ee=robot.get("ee"))
    if not rows:
        raise ExperimentError(f"experiment {name!r} has no settable keys")
    key_width = max(len(r.name) for r in rows)
    default_width = min(40, max(len(r.default) for r in rows))
    unit_width = max(len(r.unit) for r in rows)
    lines = [
        f"{name}: " + (f"§{spec.section} " if spec.section <= LAST_REPORT_SECTION else "")
        + title,
        "set with --set KEY=VALUE; values as JSON (2.0, [0, 0.1, 0.2], null, true), strings"
        " bare (integrator=rk4)",
        "",
        f"{'key':{key_width}s}  {'default':{default_width}s}  {'unit':{unit_width}s}  meaning",
    ]
    for r in rows:
        lines.append(
            f"{r.name:{key_width}s}  {r.default:{default_width}s}  {r.unit:{unit_width}s}  "
            f"{r.meaning}"
        )
    return "\n".join(lines)
