"""One row of the verification table, its verdict and the count per status."""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from ppp_pin.jsonable import jsonable

STATUSES = ("pass", "erratum", "fail", "skipped")


@dataclass(frozen=True)
class Check:
    """One verified number.

    Attributes:
        id: a stable identifier, e.g. ``"1.3/B_T_0"``.
        section: the report section.
        quantity: what is compared, in words.
        printed: the value as the report prints it (a string or numbers), or the reference
            derivation it is compared with.
        computed: ppp-pin's value (numbers or a string).
        deviation: largest absolute difference between the two over the states tried.
        tolerance: the largest deviation that counts as agreement.
        status: one of :data:`STATUSES`.
        evidence: how the computed value was obtained and what confirms it.
        erratum: the erratum's number in docs/errata.md (``"E2"``), when one is expected.
    """

    id: str
    section: str
    quantity: str
    printed: Any
    computed: Any
    deviation: float
    tolerance: float
    status: str
    evidence: str
    erratum: str | None = None

    def to_dict(self) -> dict[str, Any]:
        """The row of ``verification.json``: arrays rounded to 10 decimals, in JSON's types by
        the one rule of :func:`ppp_pin.jsonable.jsonable` (a NaN deviation is ``null``)."""
        return {
            "id": self.id,
            "section": self.section,
            "quantity": self.quantity,
            "printed": _plain(self.printed),
            "computed": _plain(self.computed),
            "deviation": jsonable(float(self.deviation)),
            "tolerance": jsonable(float(self.tolerance)),
            "status": self.status,
            "evidence": self.evidence,
            "erratum": self.erratum,
        }


def _plain(value: Any) -> Any:
    """``value``, its arrays rounded to 10 decimals, in JSON's types (:mod:`ppp_pin.jsonable`)."""
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    return jsonable(np.round(value, 10) if isinstance(value, np.ndarray) else value)


def make_check(
    id: str,
    section: str,
    quantity: str,
    printed: Any,
    computed: Any,
    deviation: float,
    tolerance: float,
    evidence: str,
    erratum: str | None = None,
) -> Check:
    """A :class:`Check` with its status decided from the deviation and the expected erratum:
    agreement (a finite deviation within the tolerance) is a pass, unless the report was
    expected to be wrong there (a fail); disagreement is an erratum when one is expected,
    else a fail."""
    agrees = bool(np.isfinite(deviation) and deviation <= tolerance)
    status = ("fail" if agrees else "erratum") if erratum else ("pass" if agrees else "fail")
    return Check(id, section, quantity, printed, computed, float(deviation), tolerance, status,
                 evidence, erratum)  # fmt: skip


def summarize(checks: Iterable[Check]) -> Mapping[str, int]:
    """Count of checks per status."""
    counts = dict.fromkeys(STATUSES, 0)
    for check in checks:
        counts[check.status] += 1
    return counts
