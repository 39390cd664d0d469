"""The names the families import, from their homes: the specification, configuration and
checks (:mod:`ppp_pin.experiments.config`) and the result (:mod:`ppp_pin.experiments.result`)."""

from ppp_pin.experiments import config, result
from ppp_pin.experiments.config import *  # noqa: F403
from ppp_pin.experiments.result import *  # noqa: F403

__all__ = [*config.__all__, *result.__all__]
