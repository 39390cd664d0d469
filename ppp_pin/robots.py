"""The built-in robots and ``--robot`` resolution, by their old name:
:mod:`ppp_pin.robot.catalog`."""

from ppp_pin.robot import catalog
from ppp_pin.robot.catalog import *  # noqa: F403

__all__ = catalog.__all__
