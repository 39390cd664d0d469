"""Gain matrices: validated at construction, stored read-only."""

from __future__ import annotations

from typing import Any

import numpy as np

from ppp_pin.errors import GainError


def gain_matrix(name: str, value: Any, size: int, positive: bool = False) -> np.ndarray:
    """A symmetric gain matrix (size, size) from a scalar, a diagonal vector or a matrix.

    Args:
        name: the gain's name in the report's notation (``"Kp"``, ``"Kd"``, ``"Md"``, ...).
        value: a number (times identity), a vector of ``size`` diagonal entries, or a matrix.
        size: its dimension.
        positive: require positive definite (e.g. a mass ``Md``), else positive semi-definite.

    Raises:
        GainError: wrong shape, non-finite, non-symmetric, or with a negative (or, with
            ``positive``, non-positive) eigenvalue; the message shows what was given.
    """
    try:
        array = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise GainError(f"{name} must be numeric, got {value!r}") from exc
    diagonal = array.ndim < 2
    if array.ndim == 0:
        array = float(array) * np.eye(size)
    elif array.ndim == 1 and array.shape == (size,):
        array = np.diag(array)
    elif array.shape != (size, size):
        raise GainError(
            f"{name} must be a scalar, a {size}-vector or a {size}x{size} matrix, "
            f"got shape {array.shape}"
        )
    if not np.isfinite(array).all():
        raise GainError(f"{name} must be finite, got {array.tolist()}")
    if diagonal:  # symmetric, its eigenvalues are its diagonal
        eigenvalues = np.sort(np.diagonal(array))
    else:
        tolerance = 1e-12 * max(1.0, float(np.abs(array).max()))
        if float(np.abs(array - array.T).max()) > tolerance:
            raise GainError(f"{name} must be symmetric, got {array.tolist()}")
        eigenvalues = np.linalg.eigvalsh(array)
    if positive and eigenvalues.min() <= 0.0:
        raise GainError(f"{name} must be positive definite, got eigenvalues {eigenvalues.tolist()}")
    if eigenvalues.min() < -1e-12 * max(1.0, np.abs(eigenvalues).max()):
        raise GainError(
            f"{name} must be positive semi-definite (no negative gain), got eigenvalues "
            f"{eigenvalues.tolist()}"
        )
    array = np.array(array)
    array.setflags(write=False)
    return array
