"""Simulation: the fixed-step simulator (:mod:`.simulator`), the settings and result of a
run (:mod:`.result`), the end stops (:mod:`.stops`), the contact environment
(:mod:`.environment`) and the physical envelope of a run (:mod:`.envelope`).
``ppp_pin.sim`` re-exports the names scripts use."""

from ppp_pin.control.controller import Controller
from ppp_pin.sim import result
from ppp_pin.sim.result import *  # noqa: F403
from ppp_pin.sim.simulator import simulate, torque_limits
from ppp_pin.sim.stops import LIMIT_TOLERANCE

__all__ = [*result.__all__, "LIMIT_TOLERANCE", "Controller", "simulate", "torque_limits"]
