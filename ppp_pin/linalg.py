"""The two small dense linear-algebra operations of the per-step laws, through SciPy's LAPACK.

Every resolved-acceleration law (report §10, 12-15) solves J_A y = a − J̇_A q̇ once per step,
and the redundancy resolution (:mod:`ppp_pin.control.redundancy`) solves with B and takes the
smallest eigenvalue of J_A B⁻¹ J_Aᵀ. For matrices of 3 to 7 rows the arithmetic costs well
under a microsecond; ``numpy.linalg.solve`` and ``eigvalsh`` add about 4 µs of argument checks
and floating-point-state handling around it, more than the rest of a law. SciPy's public
LAPACK interface (``scipy.linalg.lapack``: ``dgesv``, ``dsyev``) calls the same LAPACK routines
with about 0.5 µs around them, so the laws use these two functions; they raise numpy's
``LinAlgError`` for a singular matrix, as ``numpy.linalg`` does.
"""

from __future__ import annotations

import numpy as np
from scipy.linalg import lapack

from ppp_pin.errors import SingularMatrixError

__all__ = ["singular_matrix", "smallest_eigenvalue", "solve"]


def solve(A: np.ndarray, b: np.ndarray) -> np.ndarray:
    """x with A x = b, for a square float matrix A (m, m) and b (m,) or (m, k) (LAPACK dgesv:
    LU with partial pivoting, as ``numpy.linalg.solve``).

    Raises:
        numpy.linalg.LinAlgError: A is singular (a zero pivot) or its arguments are invalid.
    """
    _, _, x, info = lapack.dgesv(A, b)
    if info != 0:
        reason = "singular matrix" if info > 0 else f"invalid argument {-info} to dgesv"
        raise np.linalg.LinAlgError(f"{reason} (A of shape {np.shape(A)})")
    return x


def smallest_eigenvalue(A: np.ndarray) -> float:
    """The smallest eigenvalue of a symmetric float matrix A (m, m), from its lower triangle
    (LAPACK dsyev without eigenvectors, as ``numpy.linalg.eigvalsh(A)[0]``).

    Raises:
        numpy.linalg.LinAlgError: the eigenvalues did not converge.
    """
    w, _, info = lapack.dsyev(A, compute_v=0, lower=1)
    if info != 0:
        raise np.linalg.LinAlgError(f"eigenvalues did not converge (dsyev info {info})")
    return float(w[0])


def singular_matrix(name: str, A: np.ndarray, q: np.ndarray, advice: str) -> SingularMatrixError:
    """The error of a law that met the singular matrix ``name`` (e.g. ``"J_A"``) A at the
    configuration q: it names the matrix, q, A's smallest singular value and ``advice``."""
    sigma = np.linalg.svd(np.asarray(A, dtype=float), compute_uv=False)
    return SingularMatrixError(
        f"{name} ({A.shape[0]}x{A.shape[1]}) is singular at q = "
        f"{np.round(np.asarray(q, dtype=float), 6).tolist()} (smallest singular value "
        f"{sigma.min():.3g}); {advice}"
    )
