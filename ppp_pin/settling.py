"""When a run has settled: the one home of the settling rules (issue 26: one rule, one place).

Three different questions, each answered once here and used by the metrics
(:mod:`ppp_pin.experiments`, :mod:`ppp_pin.envelope`), the analysis (:mod:`ppp_pin.analysis`),
the sweep (:mod:`ppp_pin.sweep`) and the run summary (:mod:`ppp_pin.run_summary`):

- **The last window** of a run of n samples (:func:`window_rows`, :func:`last_window`): its
  last :data:`WINDOW` (10 %) of the samples, ``max(2, ceil(WINDOW n))`` rows. With n = N + 1
  samples a step dt apart these are exactly the samples with t ≥ t_0 + (1 − WINDOW)(T − t_0),
  the last 10 % of the run's duration, both ends included.
- **At rest** over the last window (:func:`at_rest`): every component's value stays within
  :data:`REST_TOLERANCE` (1 %) of its whole-run excursion max − min around its final value,
  and (velocities given) its |speed| within 1 % of its whole-run peak |speed|, each with a
  floor of :data:`FLOOR` (1e-9 in the signal's unit) for a component that never moved:
  ``|s(t) − s(T)| ≤ REST_TOLERANCE max(max s − min s, FLOOR)`` and
  ``|ṡ(t)| ≤ REST_TOLERANCE max(max |ṡ|, FLOOR)`` for t in the last window. A non-finite
  sample is not at rest.
- **The steady window** (:func:`steady_window`): the rows a steady value (a steady force, a
  steady x_e) is averaged over: the last window, and at least :data:`STEADY_MIN_TIME` (0.1 s)
  of samples a step dt apart.
- **The tracking tail** (:func:`tracking_tail`): the last :data:`TRACKING_TAIL` (2 s) of a
  tracking run (a sinusoid, the adaptive law), where its transient has decayed and its error
  is judged (the metric ``max_abs_error_last_2s``, the verifications of §8).
- **The 2 % settling time** of a response (:func:`settling_time`): the first sample time after
  the last one where |e(t)| > :data:`BAND` |e(0)| (:data:`BAND` = 2 %).
"""

from __future__ import annotations

import math

import numpy as np

__all__ = [
    "BAND",
    "FLOOR",
    "REST_TOLERANCE",
    "STEADY_MIN_TIME",
    "TRACKING_TAIL",
    "WINDOW",
    "at_rest",
    "last_window",
    "settling_time",
    "steady_window",
    "tracking_tail",
    "window_rows",
]

#: The last fraction of a run over which "at rest" is judged and steady values are read.
WINDOW = 0.1
#: "At rest": the tail stays within this fraction of the run's own excursion (and peak speed).
REST_TOLERANCE = 1e-2
#: The narrowest excursion or peak speed [the signal's unit, per s], so a still signal is at rest.
FLOOR = 1e-9
#: [s] the shortest steady window.
STEADY_MIN_TIME = 0.1
#: [s] the tail of a tracking run over which its error is judged.
TRACKING_TAIL = 2.0
#: The settling band of the 2 % settling time: 2 % of the initial error's norm.
BAND = 0.02


def window_rows(n: int) -> int:
    """The number of rows of the last window of a run of ``n`` samples: max(2, ⌈WINDOW n⌉)."""
    return max(2, math.ceil(WINDOW * n))


def last_window(n: int) -> slice:
    """The last window of a run of ``n`` samples (module docstring), as a slice of its rows."""
    return slice(n - window_rows(n), n)


def steady_window(n: int, dt: float) -> slice:
    """The rows steady values are averaged over: the last window, at least STEADY_MIN_TIME [s]
    of samples ``dt`` [s] apart."""
    return slice(n - max(window_rows(n), round(STEADY_MIN_TIME / dt)), n)


def tracking_tail(t: np.ndarray) -> np.ndarray:
    """The samples of the last TRACKING_TAIL [s] of a run sampled at times ``t`` [s] (a mask)."""
    t = np.asarray(t, dtype=float)
    return t >= t[-1] - TRACKING_TAIL


def at_rest(values: np.ndarray, velocities: np.ndarray | None = None) -> bool:
    """Whether the run is at rest over its last window (module docstring).

    Args:
        values: (n,) or (n, k) samples of the run (joint positions, a signal).
        velocities: their time derivatives (n,) or (n, k), or None to judge the values only.
    """
    values = np.asarray(values, dtype=float)
    if values.size == 0 or not np.isfinite(values).all():
        return False
    values = values.reshape(len(values), -1)
    tail = last_window(len(values))
    excursion = np.maximum(np.ptp(values, axis=0), FLOOR)
    if not (np.abs(values[tail] - values[-1]).max(axis=0) <= REST_TOLERANCE * excursion).all():
        return False
    if velocities is None:
        return True
    velocities = np.asarray(velocities, dtype=float).reshape(len(values), -1)
    if not np.isfinite(velocities).all():
        return False
    peak = np.maximum(np.abs(velocities).max(axis=0), FLOOR)
    return bool((np.abs(velocities[tail]).max(axis=0) <= REST_TOLERANCE * peak).all())


def settling_time(t: np.ndarray, error: np.ndarray, band: float = BAND) -> float | None:
    """The 2 % settling time [s] of an error signal e(t) (N, k): the first sample time after
    the last one where |e(t)| > band · |e(0)| (Euclidean norms over the k components); 0 if
    it never leaves the band (e(0) = 0), None if it is still outside at the end."""
    norms = np.linalg.norm(np.asarray(error, float).reshape(len(t), -1), axis=1)
    if norms[0] == 0.0:
        return 0.0
    last = int(np.nonzero(norms > band * norms[0])[0][-1])  # row 0 is always outside
    if last == len(t) - 1:
        return None
    return float(t[last + 1])
