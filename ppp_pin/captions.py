"""``ppp_pin.captions``: the report's own words, re-exported from :mod:`ppp_pin.report.captions`."""

from ppp_pin.report.captions import *  # noqa: F403
from ppp_pin.report.captions import __all__  # noqa: F401
