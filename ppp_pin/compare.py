"""``ppp_pin.compare``: saved runs side by side, re-exported from :mod:`ppp_pin.studies.compare`."""

from ppp_pin.studies.compare import *  # noqa: F403
from ppp_pin.studies.compare import __all__  # noqa: F401
