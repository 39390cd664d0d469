"""Checks at the public boundary: shapes and finiteness, with messages that say what was wrong."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from ppp_pin.errors import DimensionError, NonFiniteError


def vector(name: str, value: Any, size: int) -> np.ndarray:
    """Return ``value`` as a finite float vector of ``size`` entries, or raise."""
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


def configuration(robot: Any, value: Any) -> np.ndarray:
    """The joint values ``value`` of ``robot`` as Pinocchio's configuration (nq,): one value
    per degree of freedom (a continuous joint's angle [rad]) or a valid nq-configuration.
    See :func:`ppp_pin.robot.configuration`."""
    from ppp_pin.robot import configuration as robot_configuration

    return robot_configuration(robot, value)
