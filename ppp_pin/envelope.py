"""The physical envelope of a run, by its old name: :mod:`ppp_pin.sim.envelope`."""

from ppp_pin.sim import envelope
from ppp_pin.sim.envelope import *  # noqa: F403

__all__ = envelope.__all__
