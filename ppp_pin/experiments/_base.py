"""The names the families import, from their homes: the specification, configuration and
checks (:mod:`ppp_pin.experiments.configuration`) and the result
(:mod:`ppp_pin.experiments.result`)."""

from ppp_pin.experiments import configuration, result
from ppp_pin.experiments.configuration import *  # noqa: F403
from ppp_pin.experiments.result import *  # noqa: F403

__all__ = [*configuration.__all__, *result.__all__]
