"""One JSON rule for every output (issue 26): NaN -> null, +inf -> "inf", -inf -> "-inf".

Before, analysis.py's copy wrote both NaN and inf as null and experiments_help's (``show``)
wrote bare ``Infinity`` (not JSON); these tests tell those rules apart from the one kept.
"""

from __future__ import annotations

import dataclasses
import json
import math

import numpy as np

from ppp_pin import experiments_help
from ppp_pin.jsonable import jsonable


@dataclasses.dataclass(frozen=True)
class _Point:
    x: float
    tags: tuple[str, ...]


def test_rule_for_non_finite_numbers_and_containers():
    value = {
        1: np.array([np.inf, -np.inf, np.nan, 2.5]),
        "scalar": np.float32(-np.inf),
        "int": np.int64(3),
        "flag": np.bool_(True),
        "point": _Point(math.inf, ("a",)),
    }
    text = json.dumps(jsonable(value), allow_nan=False)  # strict JSON
    assert json.loads(text) == {
        "1": ["inf", "-inf", None, 2.5],
        "scalar": "-inf",
        "int": 3,
        "flag": True,
        "point": {"x": "inf", "tags": ["a"]},
    }
    assert float(json.loads(text)["1"][0]) == math.inf  # the string reads back as inf


def test_show_prints_an_infinite_default_by_the_same_rule():
    rows = experiments_help.describe("joint_pd_gravity", torque_limit=math.inf)
    shown = {row.name: row.default for row in rows}
    assert shown["torque_limit"] == '"inf"'  # json.dumps alone gives Infinity, not JSON
    json.loads(shown["torque_limit"])
