"""Cost floors of a ppp-pin run.

- :class:`PinocchioCalls`: records every call of a ``pinocchio`` function made while an
  experiment runs (setup and every step, with copies of its array arguments), then replays
  exactly that sequence with nothing else in between: what the run would cost if everything
  but Pinocchio were free. The replay loop's own overhead (~0.1 µs a call) is included.
- :func:`closed_form_pd`: the PPP under joint PD + gravity compensation in plain Python
  floats, with its constant B = diag(b1, b2, b3) and g: the floor of any Python step loop.
- :func:`stripped_loop_pd`: ppp_pin.sim's own operations for that law in one bare loop (same
  arrays, bit for bit): the floor of ppp-pin's architecture with its results unchanged.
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


def stripped_loop_pd(
    robot: Any,
    q_d: Any,
    Kp: Any,
    Kd: Any,
    *,
    duration: float,
    dt: float,
    torque_limit: float,
) -> dict[str, np.ndarray]:
    """ppp_pin.sim's loop under joint PD + gravity compensation with everything but the
    arithmetic stripped: the same Pinocchio calls and numpy operations in the same order, so
    the same arrays (q, q̇, τ_command, x), bit for bit, from rest at q = 0; the law inlined
    (no controller object, no calls but Pinocchio's and numpy's), saturation and the
    ``joint_limits="stop"`` screen kept, no block checks, no branches, no result object.

    The fastest this architecture can run the experiment while keeping its results and its
    logged quantities: what the ratio of a joint experiment can reach at best.
    """
    model, data, frame = robot.model, robot.data, robot.ee_frame_id
    nv = robot.nv
    rows = round(duration / dt) + 1
    Kp_dot, Kd_dot = np.asarray(Kp).dot, np.asarray(Kd).dot
    target = np.asarray(q_d, dtype=float)
    step = np.full(nv, dt)
    limit = np.full(nv, float(torque_limit))
    lowest = -limit
    limits = tuple(zip(lowest.tolist(), limit.tolist()))
    bounds = tuple(zip((robot.q_lower - 1e-9).tolist(), (robot.q_upper + 1e-9).tolist()))
    kinematics, place = pinocchio.forwardKinematics, pinocchio.updateFramePlacement
    aba, gravity = pinocchio.aba, pinocchio.computeGeneralizedGravity
    multiply, add, minimum, maximum = np.multiply, np.add, np.minimum, np.maximum
    q_log, dq_log = np.zeros((rows, nv)), np.zeros((rows, nv))
    cmd_log, x_log = np.empty((rows, nv)), np.empty((rows, 3))
    q_rows, dq_rows = list(q_log), list(dq_log)
    q, dq = q_rows[0], dq_rows[0]
    for k in range(rows):
        kinematics(model, data, q)
        x_log[k] = place(model, data, frame).translation
        tau = Kp_dot(target - q) - Kd_dot(dq)
        tau = cmd_log[k] = tau + gravity(model, data, q)
        if k == rows - 1:
            break
        for value, (low, high) in zip(tau.tolist(), limits):
            if not low <= value <= high:
                tau = minimum(maximum(tau, lowest), limit)
                break
        dq_next = multiply(aba(model, data, q, dq, tau), step, dq_rows[k + 1])
        dq_next += dq
        q = add(q, dq_next * step, q_rows[k + 1])
        dq = dq_next
        for value, (low, high) in zip(q.tolist(), bounds):
            if not low <= value <= high:
                raise RuntimeError("the stripped loop has no end stop: the run left its range")
    return {"q": q_log, "dq": dq_log, "tau_command": cmd_log, "x": x_log}


def captured_simulation(name: str) -> tuple[tuple[Any, ...], dict[str, Any]]:
    """The arguments of the ``simulate`` call that ``experiments.run(name)`` makes."""
    import sys

    from ppp_pin import experiments, sim

    real, captured = sim.simulate, {}

    def spy(*args: Any, **kwargs: Any) -> Any:
        captured["call"] = (args, kwargs)
        return real(*args, **kwargs)

    modules = [m for m in list(sys.modules.values()) if getattr(m, "simulate", None) is real]
    for module in modules:
        module.simulate = spy  # type: ignore[attr-defined]
    try:
        experiments.run(name)
    finally:
        for module in modules:
            module.simulate = real  # type: ignore[attr-defined]
    return captured["call"]
