"""The analysis beside a run of the same experiment: predicted vs measured 2 % settling time,
overshoot and final output, and a verdict (:func:`compare`)."""

from __future__ import annotations

from typing import Any, NamedTuple

import numpy as np

from ppp_pin.jsonable import jsonable
from ppp_pin.settling import BAND, settling_time
from ppp_pin.theory.response import Analysis, number_text, overshoot

__all__ = ["OVERSHOOT_TOLERANCE", "SETTLING_BAND", "SETTLING_TOLERANCE", "Comparison", "compare"]

#: The settling band: 2 % of the initial error's norm (:data:`ppp_pin.settling.BAND`).
SETTLING_BAND = BAND
#: Relative tolerance on the settling time in :func:`compare` (plus two steps dt).
SETTLING_TOLERANCE = 0.05
#: Overshoot tolerance in :func:`compare` [percentage points].
OVERSHOOT_TOLERANCE = 2.0


class Comparison(NamedTuple):
    """Predicted vs measured settling time [s], overshoot [%] and equilibrium, with a verdict."""

    predicted_settling_time: float | None
    measured_settling_time: float | None
    predicted_overshoot: float
    measured_overshoot: float
    equilibrium: np.ndarray
    final: np.ndarray
    equilibrium_gap: float
    verdict: str
    agrees: bool

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready (arrays as lists, NaN null, ±∞ "inf"/"-inf": :mod:`ppp_pin.jsonable`)."""
        return jsonable(self._asdict())

    def summary(self) -> str:
        """One line: predicted vs measured settling and overshoot, the final gap, the verdict."""
        return (
            f"settling (2 %): predicted {number_text(self.predicted_settling_time)} s, measured "
            f"{number_text(self.measured_settling_time)} s; overshoot: predicted "
            f"{self.predicted_overshoot:.3g} %, measured {self.measured_overshoot:.3g} %; "
            f"final vs equilibrium {self.equilibrium_gap:.3g}; verdict: {self.verdict}"
        )


def compare(analysis: Analysis, result: Any) -> Comparison:
    """The analysis beside a run of the same experiment (an ExperimentResult or
    SimulationResult): the measured output error e(t) = y(t) − y* (y = q or x_e) by the rules of
    :func:`settling_time` and :func:`overshoot`, the final y vs y*.

    Verdict ``"agrees"`` when the settling times differ by at most 5 % of the prediction plus
    two steps, the overshoots by at most 2 percentage points and the final output lies within
    2 % of the initial error of y*; ``"not comparable"`` when the analysis is not ``valid``
    (the reasons are its notes); else ``"disagrees"``.
    """
    sim = getattr(result, "sim", result)
    loop = analysis.loop
    y_star = analysis.loop.output(
        np.concatenate([analysis.equilibrium["q"], np.zeros(loop.n - loop.robot.nv)])
    )
    y = sim.q if loop.task is None else sim.x
    error = y - y_star
    measured = settling_time(sim.t, error)
    measured_over = overshoot(error)
    gap = float(np.linalg.norm(error[-1]))
    scale = float(np.linalg.norm(error[0])) or 1.0
    predicted = analysis.settling_time_2pct
    settle_ok = (predicted is None and measured is None) or (
        predicted is not None
        and measured is not None
        and abs(measured - predicted) <= SETTLING_TOLERANCE * predicted + 2 * sim.settings.dt
    )
    over_ok = abs(measured_over - analysis.overshoot) <= OVERSHOOT_TOLERANCE
    final_ok = gap <= SETTLING_BAND * scale
    agrees = bool(settle_ok and over_ok and final_ok)
    if not analysis.valid:
        verdict = "not comparable (" + "; ".join(analysis.reasons) + ")"
    else:
        verdict = "agrees" if agrees else "disagrees"
    return Comparison(
        predicted, measured, analysis.overshoot, measured_over, y_star, y[-1], gap, verdict, agrees
    )

