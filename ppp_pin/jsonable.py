"""The one converter to JSON's types, used by every file and output the package writes.

Rule (docs/interface.md, "JSON files"):

- numpy arrays become (nested) lists, numpy scalars Python numbers and bools;
- mappings become objects with string keys, tuples and lists arrays, dataclass instances the
  object of their fields (:func:`dataclasses.asdict`);
- a non-finite float is NaN → ``null``, +∞ → ``"inf"``, −∞ → ``"-inf"``: the output is strict
  JSON (``json.dumps(..., allow_nan=False)`` accepts it) and an infinite number (a margin
  that does not exist, a joint without a limit) stays distinct from a missing one;
- anything else is returned unchanged (``json.dumps`` then raises on what it cannot write).

It reads ``json.loads`` back with :func:`float` on the strings: ``float("inf")`` is ∞.

>>> jsonable({"a": float("nan"), "b": (1.0, float("-inf"))})
{'a': None, 'b': [1.0, '-inf']}
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from typing import Any

import numpy as np

__all__ = ["jsonable"]


def jsonable(value: Any) -> Any:
    """``value`` in JSON's types by the rule of the module docstring (NaN → ``null``,
    ±∞ → ``"inf"`` / ``"-inf"``), recursively through mappings, sequences, numpy arrays and
    dataclasses."""
    if isinstance(value, np.ndarray):
        return jsonable(value.tolist())
    if isinstance(value, np.generic):
        return jsonable(value.item())
    if isinstance(value, Mapping):
        return {str(k): jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [jsonable(v) for v in value]
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return jsonable(dataclasses.asdict(value))
    if isinstance(value, float) and not math.isfinite(value):
        return None if math.isnan(value) else ("inf" if value > 0 else "-inf")
    return value
