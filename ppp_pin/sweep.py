"""``ppp_pin.sweep``: the parameter sweeps, re-exported from :mod:`ppp_pin.studies`."""

from ppp_pin.studies import *  # noqa: F403
from ppp_pin.studies import __all__  # noqa: F401
