"""The closed-loop theory beside a run: what ``ppp-pin run`` prints and the report page shows.

For a run, :func:`of_run` analyses the very configuration it ran with
(:func:`ppp_pin.theory.response.analyze_loop`: equilibrium, linearised loop, modes) and
compares it with the run (:func:`ppp_pin.theory.compare.compare`: predicted vs measured 2 %
settling time and overshoot, final state vs equilibrium, verdict). :func:`html` renders that
as a table and the pole plot (s-plane and the sampled loop's z-plane with the unit circle) for
the page. A run on another robot (``setup`` derived from it) gets the analysis of the same
set-up on the robot it was simulated on; an experiment the analysis does not cover gets no
theory; an analysis that fails says why instead. The same by experiment name and overrides
(the catalogue's): :func:`ppp_pin.analysis.beside`.
"""

from __future__ import annotations

import html as html_escape
import io
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from ppp_pin.errors import PppPinError
from ppp_pin.theory.compare import compare
from ppp_pin.theory.loop import config_loop, covers
from ppp_pin.theory.response import Analysis, analyze_loop

__all__ = ["Beside", "compared", "html", "of_run"]


@dataclass(frozen=True)
class Beside:
    """The analysis of a run's configuration and its comparison with the run.

    Attributes:
        analysis: the :class:`~ppp_pin.analysis.Analysis`, or None when there is none.
        comparison: the :class:`~ppp_pin.analysis.Comparison`, or None.
        reason: why there is no analysis (None when there is one).
    """

    analysis: Any
    comparison: Any
    reason: str | None = None

    def line(self) -> str:
        """One line for ``ppp-pin run``."""
        if self.comparison is None:
            return f"theory: {self.reason}"
        return f"theory: {self.comparison.summary()}"


def of_run(result: Any, robot: Any = None) -> Beside:
    """The theory of the very configuration ``result`` ran with (``result.config``, its
    overrides included), on ``robot`` for a set-up derived for it (None: the robot it was
    simulated on). Nothing is built again but the loop: this is what ``ppp-pin run`` prints
    and the report page shows."""
    if robot is None and result.setup is not None:
        robot = result.sim.robot

    return compared(
        result,
        lambda: analyze_loop(config_loop(result.config, robot, result.name), result.name),
    )


def compared(result: Any, analyse: Callable[[], Analysis]) -> Beside:
    """``analyse()`` beside ``result``, or why there is none (no analysis of the experiment,
    a prediction that is not finite, an analysis that fails)."""
    name = result.name
    if not covers(result.config):
        return Beside(None, None, f"no analysis of {name!r}")
    try:
        with np.errstate(over="raise", invalid="raise", divide="raise"):
            found = analyse()
            return Beside(found, compare(found, result))
    except FloatingPointError as exc:  # e.g. the sampled linear loop grows without bound
        return Beside(None, None, f"the linear prediction is not finite ({exc})")
    except (PppPinError, ValueError, ArithmeticError) as exc:
        return Beside(None, None, f"the analysis failed: {exc}")


def _pole_svg(found: Any, prefix: str) -> str:
    """The pole plot as an inline SVG element (text kept as text), its element ids prefixed
    with ``prefix`` so that several plots on one page keep their ids unique."""
    import matplotlib
    from matplotlib.figure import Figure

    from ppp_pin.theory.plot import pole_plot

    figure = Figure(figsize=(7.0, 3.0), layout="constrained")
    pole_plot(found, figure.subplots(1, 2))
    stream = io.StringIO()
    with matplotlib.rc_context({"svg.fonttype": "none"}):
        figure.savefig(stream, format="svg")
    text = stream.getvalue()
    text = text[text.index("<svg") :]
    for before, after in (('id="', f'id="{prefix}-'), ("url(#", f"url(#{prefix}-"),
                          ('href="#', f'href="#{prefix}-')):  # fmt: skip
        text = text.replace(before, after)
    return text


def _robot_words(choice: Mapping[str, Any] | None) -> list[str]:
    """``--robot R --ee FRAME`` of a run's ``choice`` (a loaded robot by its name)."""
    words = []
    for key, value in (choice or {}).items():
        if value is not None:
            words += [f"--{key}", str(getattr(value, "name", value))]
    return words


def _number(value: Any, unit: str = "") -> str:
    if value is None:
        return "—"
    return f"{float(value):.6g}{unit}"


def html(result: Any, choice: Mapping[str, Any] | None = None) -> str:
    """The theory of ``result`` (:func:`of_run`) for the report page: a table (predicted vs
    measured) and the pole plot, or a line saying why there is none; ``choice``: the
    ``robot=``, ``ee=`` the run was made with (for the ``ppp-pin analyze`` command shown)."""
    found = of_run(result)
    if found.comparison is None:
        return f'<p class="theory">Closed-loop theory: {html_escape.escape(found.reason or "")}</p>'
    c, a = found.comparison, found.analysis
    rows = [
        ("2 % settling time [s]", _number(c.predicted_settling_time),
         _number(c.measured_settling_time)),
        ("overshoot [%]", _number(c.predicted_overshoot), _number(c.measured_overshoot)),
        ("final state vs equilibrium", "0", _number(c.equilibrium_gap)),
        ("spectral radius of the sampled loop", _number(a.spectral_radius), "—"),
        ("largest stable dt [s]", _number(a.max_stable_dt), _number(a.loop.dt)),
    ]  # fmt: skip
    body = "".join(
        f"<tr><td>{html_escape.escape(label)}</td><td>{predicted}</td><td>{measured}</td></tr>"
        for label, predicted, measured in rows
    )
    notes = "".join(f"<li>{html_escape.escape(note)}</li>" for note in a.notes)
    command = " ".join([getattr(result.config, "command_name", result.name),
                        *_robot_words(choice)])
    return (
        '<div class="theory"><p>Closed-loop theory (<code>ppp-pin analyze '
        f"{html_escape.escape(command)}</code>): verdict "
        f"<strong>{html_escape.escape(c.verdict)}</strong></p>"
        "<table><tr><th>quantity</th><th>predicted</th><th>measured / used</th></tr>"
        f"{body}</table>"
        f'<figure class="poles" aria-label="poles of {html_escape.escape(result.name)}">'
        f"{_pole_svg(a, 'poles-' + result.name)}</figure>"
        + (f"<ul>{notes}</ul>" if notes else "")
        + "</div>"
    )
