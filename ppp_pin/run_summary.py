"""A few lines about how a run went, for ``ppp-pin run``: error, settling, saturation, limits.

:func:`summarize` reads a :class:`~ppp_pin.experiments.ExperimentResult`'s arrays only:

- the final error: |f_d − f_e| along the contact normal for force control (the report's
  §14-15 regulate a force), else the norm of the last position error q_d − q or x_d − x_e;
- settled: with a reference at rest over the run's last window (the last 10 % of its samples,
  :func:`ppp_pin.settling.last_window`), the robot is at rest too, by the one rule
  :func:`ppp_pin.settling.at_rest` (q and q̇ of a joint-space run, as the metric ``settled``;
  x_e and ẋ_e of a task-space one); with a moving reference, the error does not grow (its
  peak over the last window at most :data:`ENVELOPE_TOLERANCE` above its peak over the
  second half of the run before it);
- the fraction of samples in torque saturation and the joint-limit events.

A run that saturates on more than :data:`SATURATION_WARNING` of its samples (a bang-bang
limit cycle, say) or does not settle gets a warning.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from ppp_pin import settling

if TYPE_CHECKING:
    from ppp_pin.sim.result import Run

__all__ = [
    "ENVELOPE_TOLERANCE",
    "SATURATION_WARNING",
    "RunSummary",
    "summarize",
]

#: Relative growth of the error's peak, last window against the second half, still settled.
ENVELOPE_TOLERANCE = 0.1
#: Saturation fraction above which the run is reported as saturating most of the time.
SATURATION_WARNING = 0.5


@dataclass(frozen=True)
class RunSummary:
    """What :func:`summarize` found; :meth:`lines` and :meth:`warnings` put it in words."""

    name: str
    error_label: str
    final_error: float
    unit: str
    settled: bool
    why_not_settled: str
    saturation_fraction: float
    limit_events: tuple[str, ...]

    def lines(self) -> list[str]:
        """One line: final error, settled or not, saturation fraction, joint-limit events."""
        settled = "settled" if self.settled else f"NOT settled ({self.why_not_settled})"
        events = "; ".join(self.limit_events) if self.limit_events else "none"
        return [
            f"{self.error_label} {self.final_error:.3g} {self.unit}, {settled}, torque saturated "
            f"on {100 * self.saturation_fraction:.1f} % of samples, joint-limit events: {events}"
        ]

    def warnings(self) -> list[str]:
        """The warnings a user must not miss (empty for a well-behaved run)."""
        out = []
        if self.saturation_fraction > SATURATION_WARNING:
            out.append(
                f"{self.name} saturates the torque on {100 * self.saturation_fraction:.0f} % "
                "of its samples: the law asks for more than the limit most of the time (gains "
                "too high or a target out of reach), so the run does not show the law's "
                "behaviour"
            )
        if not self.settled:
            out.append(f"{self.name} does not settle: {self.why_not_settled}")
        return out


def _unit(result: Run, kind: str) -> str:
    if kind == "x":
        return "m"
    units = set(result.sim.joint_units)
    return units.pop() if len(units) == 1 else "m or rad"


def _settling(
    result: Run, kind: str, reference: np.ndarray | None, error: np.ndarray | None
) -> tuple[bool, str]:
    sim = result.sim
    n = len(sim.t)
    last = settling.last_window(n)
    moving = reference is not None and float(np.ptp(reference[last], axis=0).max()) > 1e-9
    if not moving or error is None:
        # at rest: the joints for a joint-space run, the end effector for a task-space one
        # (a redundant arm may drift in its null space with the task settled)
        position = sim.q if kind == "q" else sim.x
        velocity = sim.dq if kind == "q" else np.gradient(sim.x, sim.t, axis=0)
        if settling.at_rest(position, velocity):
            return True, ""
        speed = float(np.abs(velocity[last]).max())
        what = "the robot" if kind == "q" else "the end effector"
        return False, (
            f"the reference is at rest but {what} is not: it moves at up to {speed:.3g} "
            f"{_unit(result, kind)}/s over the last {100 * settling.WINDOW:.0f} % of the run "
            f"(at rest: within {100 * settling.REST_TOLERANCE:.0f} % of its excursion and of "
            "its peak speed)"
        )
    size = np.linalg.norm(error, axis=1)
    now, before = float(size[last].max()), float(size[n // 2 : last.start].max(initial=0.0))
    if now <= (1 + ENVELOPE_TOLERANCE) * before + 1e-9:
        return True, ""
    return False, (
        f"the tracking error grows: peak {now:.3g} over the last "
        f"{100 * settling.WINDOW:.0f} % of the run against {before:.3g} over the second half "
        "before it"
    )


def summarize(result: Run) -> RunSummary:
    """How the run went, from its arrays (see the module docstring for the criteria)."""
    sim = result.sim
    signals = sim.signals
    if "x_d" in signals:
        kind, reference, actual = "x", signals["x_d"], sim.x
    elif "q_d" in signals:
        kind, reference, actual = "q", signals["q_d"], sim.q
    else:
        kind, reference, actual = "q", None, None
    error = None if reference is None else reference - actual
    settled, why = _settling(result, kind if reference is not None else "x", reference, error)
    if "f_d" in signals and sim.environment is not None:
        normal = sim.environment.n
        label, unit = "final force error |f_d - f_e|", "N"
        final = float(abs((signals["f_d"][-1] - sim.h_e[-1]) @ normal))
    elif error is not None:
        label, unit = "final error", _unit(result, kind)
        final = float(np.linalg.norm(error[-1]))
    else:
        label, unit, final = "final speed", _unit(result, "q") + "/s", float(
            np.abs(sim.dq[-1]).max())
    events = tuple(
        f"{event.joint} {event.side} limit {event.limit:.6g} passed (worst {event.worst_value:.6g}"
        f" at t = {event.first_time:.3g} s first)"
        for event in sim.limit_events
    )
    return RunSummary(
        name=result.name,
        error_label=label,
        final_error=final,
        unit=unit,
        settled=settled,
        why_not_settled=why,
        saturation_fraction=sim.saturation_fraction,
        limit_events=events,
    )
