"""numpy.linalg's LAPACK kernels for small float64 matrices, without the wrappers (issue 7).

Each function calls the gufunc that ``np.linalg.solve`` / ``inv`` / ``eigvalsh`` calls, so it
returns the same numbers bit for bit, without the wrapper's conversions and checks (3 to 8 µs
of its cost for a 3x3 or 6x6 matrix). On a singular (or non-finite) matrix the gufunc runs
under the caller's floating-point settings, not numpy's: its result is not finite, or (with
``np.errstate(invalid="raise")`` or warnings as errors) it raises; either way the numpy function
then recomputes it and raises its own LinAlgError, as before. One difference remains: under
numpy's default settings the gufunc first warns "invalid value encountered" (RuntimeWarning).
The arguments must be float64 arrays of valid shapes.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

_UMATH = getattr(np.linalg, "_umath_linalg", None)
_SOLVE1 = getattr(_UMATH, "solve1", None)  # b (m,)
_SOLVE = getattr(_UMATH, "solve", None)  # b (m, k)
_INV = getattr(_UMATH, "inv", None)
_EIGVALSH = getattr(_UMATH, "eigvalsh_lo", None)  # np.linalg.eigvalsh's default UPLO="L"


def _checked(gufunc: Any, numpy_function: Any, *arrays: np.ndarray) -> np.ndarray:
    """``gufunc(*arrays)``, or ``numpy_function(*arrays)`` (which raises numpy's LinAlgError)
    if the gufunc is missing, fails, or gives a result that is not finite."""
    if gufunc is not None:
        try:
            x = gufunc(*arrays, signature="dd->d" if len(arrays) == 2 else "d->d")
        except (FloatingPointError, RuntimeWarning):  # np.errstate(invalid="raise"), -W error
            return numpy_function(*arrays)
        if math.isfinite(sum(x.ravel().tolist())):
            return x
    return numpy_function(*arrays)


def solve(A: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``np.linalg.solve(A, b)`` for a square A (m, m) and b (m,) or (m, k)."""
    return _checked(_SOLVE1 if b.ndim == 1 else _SOLVE, np.linalg.solve, A, b)


def inv(A: np.ndarray) -> np.ndarray:
    """``np.linalg.inv(A)`` for a square A (m, m)."""
    return _checked(_INV, np.linalg.inv, A)


def eigvalsh(A: np.ndarray) -> np.ndarray:
    """``np.linalg.eigvalsh(A)`` (ascending, from the lower triangle) for a symmetric A."""
    return _checked(_EIGVALSH, np.linalg.eigvalsh, A)
