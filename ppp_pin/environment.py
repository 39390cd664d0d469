"""The contact environment, by its old name: :mod:`ppp_pin.sim.environment`."""

from ppp_pin.sim import environment
from ppp_pin.sim.environment import *  # noqa: F403

__all__ = environment.__all__
