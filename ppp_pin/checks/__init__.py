"""The verification table of ``ppp-pin report``: one pipeline for every robot.

Every robot gets the crossed checks (:mod:`ppp_pin.checks.crossed`: each model quantity from
two independent derivations, every run against its theory and its equations of motion); the
report's PPP, recognised by its model (:func:`ppp_pin.checks.printed.applies`), also gets the
report's printed numbers and errata (:mod:`ppp_pin.checks.printed`), and its own runs' checks
speak in the report's voice. Each :class:`Check` has a status:

- ``"pass"``: the report (or the reference derivation) is right, within the tolerance;
- ``"erratum"``: the report is wrong, as expected and documented in ``docs/errata.md``; the
  computed value is itself confirmed by an independent reference (named in ``evidence``);
- ``"fail"``: something is not as expected — a printed value that should agree does not, a
  known erratum that suddenly agrees, or two of our own independent computations that
  disagree. ``ppp-pin report`` exits 1 on any failure;
- ``"skipped"``: not compared (sympy checks when the symbolic derivation ran out of its time
  budget): counted neither as a pass nor as a failure.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from ppp_pin.checks import crossed, printed
from ppp_pin.checks.check import STATUSES, Check, make_check, summarize
from ppp_pin.checks.crossed import CLAIMS, experiment_checks
from ppp_pin.robot import Robot

__all__ = ["CLAIMS", "STATUSES", "Check", "experiment_checks", "make_check", "summarize", "verify"]


def verify(
    robot: Robot,
    results: Mapping[str, Any],
    chain: Any = None,
    budget: float | None = None,
    *,
    derived: bool = False,
) -> list[Check]:
    """The whole table: the report's printed numbers where ``robot`` is the report's PPP, the
    crossed model checks (``chain``, ``budget``, ``derived``: as
    :func:`ppp_pin.checks.crossed.model_checks`) and the checks of every run in ``results``."""
    report = printed.applies(robot)
    own = printed.model_checks(robot) if report else []
    return [*own, *crossed.model_checks(robot, chain, budget, derived=derived),
            *experiment_checks(results, report)]  # fmt: skip
