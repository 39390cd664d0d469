"""The report's verification table under its former name: :mod:`ppp_pin.checks` (the one
pipeline), with ``model_checks`` the report's printed numbers
(:func:`ppp_pin.checks.printed.model_checks`) and ``experiment_checks`` its runs' checks in the
report's voice."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from ppp_pin import checks
from ppp_pin.checks import STATUSES, Check, make_check, summarize, verify
from ppp_pin.checks.printed import model_checks

__all__ = ["STATUSES", "Check", "experiment_checks", "make_check", "model_checks", "summarize",
           "verify"]  # fmt: skip


def experiment_checks(results: Mapping[str, Any]) -> list[checks.Check]:
    """The checks of the report's runs (:func:`ppp_pin.checks.experiment_checks`)."""
    return checks.experiment_checks(results, report=True)
