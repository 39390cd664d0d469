"""Report sections 1-5 as data and as text, at their old name: :mod:`ppp_pin.model.info`
(:func:`model_sections`) and :mod:`ppp_pin.model.text` (:func:`render_text`)."""

from ppp_pin.model.info import (
                                DEFAULT_SYMBOLIC_BUDGET,
                                default_configuration,
                                default_q,
                                dynamics_reason,  # fmt: skip
                                model_sections,
)
from ppp_pin.model.text import joint_limits_text, render_text

__all__ = ["DEFAULT_SYMBOLIC_BUDGET", "default_configuration", "default_q",
           "dynamics_reason", "joint_limits_text", "model_sections", "render_text"]  # fmt: skip
