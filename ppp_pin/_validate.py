"""Checks at the public boundary: shapes and finiteness, with messages that say what was wrong."""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np

from ppp_pin.errors import DimensionError, NonFiniteError

_FLOAT64 = np.dtype(np.float64)


def vector(name: str, value: Any, size: int) -> np.ndarray:
    """Return ``value`` as a finite float vector of ``size`` entries, or raise.

    A float64 array of the right shape is returned as it is (not copied); its finiteness is
    checked through the sum of its entries, which is finite when every entry is (an overflow
    of finite entries falls back to the entry-by-entry check).
    """
    if type(value) is np.ndarray and value.dtype is _FLOAT64 and value.shape == (size,):
        if math.isfinite(sum(value.tolist())) or np.all(np.isfinite(value)):
            return value
        raise NonFiniteError(f"{name} must be finite, got {value.tolist()}")
    try:
        array = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise DimensionError(f"{name} must be a vector of {size} numbers, got {value!r}") from exc
    if array.ndim == 2 and 1 in array.shape and array.size == size:
        array = array.reshape(size)
    if array.shape != (size,):
        raise DimensionError(f"{name} must have shape ({size},), got shape {array.shape}")
    if not np.all(np.isfinite(array)):
        raise NonFiniteError(f"{name} must be finite, got {array.tolist()}")
    return array


def vectors(size: int | Callable[[str], int], **named: Any) -> tuple[np.ndarray, ...]:
    """Each of ``named`` as :func:`vector` of ``size`` entries (or ``size(name)``), in order."""
    if callable(size):
        return tuple(vector(name, value, size(name)) for name, value in named.items())
    return tuple(vector(name, value, size) for name, value in named.items())


def matrix(name: str, value: Any, shape: tuple[int, int]) -> np.ndarray:
    """Return ``value`` as a finite float matrix of ``shape``, or raise."""
    if type(value) is np.ndarray and value.dtype is _FLOAT64 and value.shape == shape:
        if math.isfinite(float(np.einsum("ij,ij->", value, value))) or np.all(np.isfinite(value)):
            return value
        raise NonFiniteError(f"{name} must be finite, got {value.tolist()}")
    try:
        array = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise DimensionError(f"{name} must be a {shape} matrix, got {value!r}") from exc
    if array.shape != shape:
        raise DimensionError(f"{name} must have shape {shape}, got shape {array.shape}")
    if not np.all(np.isfinite(array)):
        raise NonFiniteError(f"{name} must be finite, got {array.tolist()}")
    return array


def positive_scalar(name: str, value: Any) -> float:
    """Return ``value`` as a finite float > 0, or raise."""
    try:
        number = float(value)
    except (TypeError, ValueError) as exc:
        raise DimensionError(f"{name} must be a positive number, got {value!r}") from exc
    if not np.isfinite(number) or number <= 0.0:
        raise NonFiniteError(f"{name} must be a finite number > 0, got {value!r}")
    return number


def non_negative_scalar(name: str, value: Any) -> float:
    """Return ``value`` as a finite float >= 0, or raise."""
    try:
        number = float(value)
    except (TypeError, ValueError) as exc:
        raise DimensionError(f"{name} must be a number >= 0, got {value!r}") from exc
    if isinstance(value, bool) or not np.isfinite(number) or number < 0.0:
        raise NonFiniteError(f"{name} must be a finite number >= 0, got {value!r}")
    return number
