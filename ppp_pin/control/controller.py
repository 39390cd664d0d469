"""What the simulator drives: a sampled controller, and the adapter for a plain function.

A controller is a law bound to its references (and any internal states: an integrator, an
estimate, a compliant frame). :func:`ppp_pin.sim.simulate` uses three methods:

1. ``reset(sample_times)``: once before the run, with every sample time t_k [s] of it,
   (N,): back to the initial internal state; a reference may be sampled at all times at once.
2. ``command(t, state) -> tau``: once per sample, in order, with the time t [s] and the
   :class:`~ppp_pin.state.RobotState` (q, q̇, measured h_e) of the plant: the joint torques
   τ (nv,) the law asks for (saturation is the simulator's). The state is the simulator's: to
   be read during the call, not kept.
3. ``signals() -> {name: array}``: after the run, the signals to log (``q_d``, ``x_d``,
   ``f_d``, ``theta_hat``, ...), each (N, ...), one row per sample.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import Any, Protocol, runtime_checkable

import numpy as np

from ppp_pin.errors import DimensionError, InvalidArgumentError
from ppp_pin.state import RobotState

__all__ = ["Controller", "FunctionController", "as_controller"]


@runtime_checkable
class Controller(Protocol):
    """The sampled-controller protocol of :func:`ppp_pin.sim.simulate` (module docstring)."""

    def reset(self, sample_times: np.ndarray) -> None: ...

    def command(self, t: float, state: RobotState) -> np.ndarray: ...

    def signals(self) -> Mapping[str, np.ndarray]: ...


class FunctionController:
    """A controller from a plain function ``function(t, q, dq, h_e)``.

    The function gets copies of the state's q, q̇ and h_e [N] (3,) and returns the torques τ
    (nv,), or ``(tau, signals)`` with a mapping of fixed-shape arrays to log. An object with a
    ``reset()`` method of no argument (the 0.1 controller form) is reset before each run.
    """

    def __init__(self, function: Callable[..., Any]) -> None:
        if not callable(function):
            raise InvalidArgumentError(
                f"a controller needs reset/command/signals methods or must be callable as "
                f"f(t, q, dq, h_e), got {function!r}"
            )
        self.function = function
        self._logged: dict[str, list[np.ndarray]] = {}

    def reset(self, sample_times: np.ndarray) -> None:
        """Forget the logged signals; reset the wrapped object if it has ``reset()``."""
        self._logged = {}
        reset = getattr(self.function, "reset", None)
        if callable(reset):
            reset()

    def command(self, t: float, state: RobotState) -> np.ndarray:
        """τ of ``function(t, q, dq, h_e)``, its signals kept for :meth:`signals`."""
        out = self.function(t, state.q.copy(), state.dq.copy(), np.array(state.h_e))
        signals: Mapping[str, Any] = {}
        if isinstance(out, tuple) and len(out) == 2 and isinstance(out[1], Mapping):
            out, signals = out
        try:
            tau = np.asarray(out, dtype=float)
        except (TypeError, ValueError) as exc:
            raise DimensionError(
                f"the controller returned {out!r} at t = {t:.4f} s; it must return "
                f"{state.model.nv} joint torques (or (tau, signals))"
            ) from exc
        if tau.size == state.model.nv:  # e.g. a (1, nv) row: the torques all the same
            tau = tau.reshape(state.model.nv)
        for key, value in signals.items():
            self._logged.setdefault(key, []).append(np.array(value, dtype=float))
        return tau

    def signals(self) -> dict[str, np.ndarray]:
        """The signals the function returned, one row per sample."""
        return {key: np.array(rows) for key, rows in self._logged.items()}


def as_controller(controller: Any) -> Controller:
    """``controller`` if it has the protocol's three methods, else :class:`FunctionController`
    of it (a plain function, or a 0.1 controller called as ``controller(t, q, dq, h_e)``)."""
    if all(callable(getattr(controller, name, None)) for name in ("reset", "command", "signals")):
        return controller  # type: ignore[no-any-return]
    return FunctionController(controller)
