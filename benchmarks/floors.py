"""Cost floors of a ppp-pin run (issue 7).

- :class:`PinocchioCalls`: records every call of a ``pinocchio`` function made while an
  experiment runs (setup and every step, with copies of its array arguments), then replays
  exactly that sequence with nothing else in between: what the run would cost if everything
  but Pinocchio were free. The replay loop's own overhead (~0.1 µs a call) is included.
- :func:`closed_form_pd`: the PPP under joint PD + gravity compensation in plain Python
  floats, with its constant B = diag(b1, b2, b3) and g: the floor of any Python step loop.
"""

from __future__ import annotations

import functools
import inspect
from collections import Counter
from typing import Any

import numpy as np
import pinocchio


def _copy(value: Any) -> Any:
    return value.copy() if isinstance(value, np.ndarray) else value


def _is_pinocchio_function(value: Any) -> bool:
    if type(value).__module__ == "Boost.Python" and type(value).__name__ == "function":
        return True
    return inspect.isfunction(value) and str(value.__module__).startswith("pinocchio")


class PinocchioCalls:
    """Context manager recording the ``pinocchio`` calls made inside it (outermost only).

    Calls through module attributes (``pin.aba(...)``) are seen; methods of Pinocchio objects
    (``data.oMf[i]``, ``placement.translation``) are glue and are not.
    """

    def __init__(self) -> None:
        self.calls: list[tuple[Any, tuple[Any, ...], dict[str, Any]]] = []
        self._saved: dict[str, Any] = {}
        self._depth = 0

    def _wrap(self, function: Any) -> Any:
        @functools.wraps(function)
        def recorder(*args: Any, **kwargs: Any) -> Any:
            if self._depth:
                return function(*args, **kwargs)
            self.calls.append(
                (
                    function,
                    tuple(_copy(a) for a in args),
                    {k: _copy(v) for k, v in kwargs.items()},
                )
            )
            self._depth += 1
            try:
                return function(*args, **kwargs)
            finally:
                self._depth -= 1

        return recorder

    def __enter__(self) -> PinocchioCalls:
        for name in dir(pinocchio):
            value = getattr(pinocchio, name)
            if _is_pinocchio_function(value):
                self._saved[name] = value
                setattr(pinocchio, name, self._wrap(value))
        return self

    def __exit__(self, *exc: Any) -> None:
        for name, value in self._saved.items():
            setattr(pinocchio, name, value)
        self._saved.clear()

    def replay(self) -> None:
        """Call the recorded sequence again, in order, with the recorded arguments."""
        for function, args, kwargs in self.calls:
            function(*args, **kwargs)

    def counts(self) -> Counter[str]:
        """How often each function was called."""
        return Counter(function.__name__ for function, _, _ in self.calls)


def closed_form_pd(
    q_d: tuple[float, float, float],
    Kp: float,
    Kd: float,
    b: tuple[float, float, float],
    g: tuple[float, float, float],
    *,
    duration: float,
    dt: float,
    torque_limit: float,
) -> np.ndarray:
    """The PPP under τ = g + Kp (q_d − q) − Kd q̇ in Python floats, from rest at q = 0.

    Plant b_i q̈_i + g_i = τ_i (constant B = diag(b), g; C = 0), ±``torque_limit``
    saturation, semi-implicit Euler as ppp_pin.sim: q̇ ← q̇ + dt q̈, q ← q + dt q̇.

    Returns:
        (steps + 1, 9): q, q̇, τ per sample.
    """
    steps = round(duration / dt)
    b1, b2, b3 = b
    g1, g2, g3 = g
    r1, r2, r3 = q_d
    hi, lo = torque_limit, -torque_limit
    q1 = q2 = q3 = v1 = v2 = v3 = 0.0
    log: list[tuple[float, ...]] = [()] * (steps + 1)
    for k in range(steps + 1):
        t1 = g1 + Kp * (r1 - q1) - Kd * v1
        t2 = g2 + Kp * (r2 - q2) - Kd * v2
        t3 = g3 + Kp * (r3 - q3) - Kd * v3
        t1 = hi if t1 > hi else lo if t1 < lo else t1
        t2 = hi if t2 > hi else lo if t2 < lo else t2
        t3 = hi if t3 > hi else lo if t3 < lo else t3
        log[k] = (q1, q2, q3, v1, v2, v3, t1, t2, t3)
        v1 += dt * ((t1 - g1) / b1)
        v2 += dt * ((t2 - g2) / b2)
        v3 += dt * ((t3 - g3) / b3)
        q1 += dt * v1
        q2 += dt * v2
        q3 += dt * v3
    return np.array(log)
