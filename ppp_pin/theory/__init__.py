"""The closed-loop theory of a robot under a law: nothing here knows the experiment catalogue.

- :mod:`~ppp_pin.theory.loop`: :class:`ClosedLoop` (the vector field f(X)), ``config_loop``
  (the loop of a configuration, ``config.loop(robot)``), ``numerical_jacobian``;
- :mod:`~ppp_pin.theory.linearize`: the equilibrium, A = ∂f/∂X (closed form and finite
  differences), the sampled loop's map Φ(dt), ``max_stable_dt``, the force loop's margins;
- :mod:`~ppp_pin.theory.response`: :class:`Analysis`, ``analyze_loop`` (modes, predicted
  settling and overshoot, validity), ``overshoot``;
- :mod:`~ppp_pin.theory.compare`: predicted vs measured (``compare``);
- :mod:`~ppp_pin.theory.design`: ``pd_gains``, ``task_pd_gains``;
- :mod:`~ppp_pin.theory.plot`: pole and prediction plots;
- :mod:`~ppp_pin.theory.runs`: the theory beside a run (``of_run``, ``html``).

By experiment name (the catalogue's, :mod:`ppp_pin.experiments`): :mod:`ppp_pin.analysis`.
"""

from ppp_pin.theory.compare import (
    OVERSHOOT_TOLERANCE,
    SETTLING_BAND,
    SETTLING_TOLERANCE,
    Comparison,
    compare,
)
from ppp_pin.theory.design import Gains, pd_gains, task_pd_gains
from ppp_pin.theory.linearize import (
    AnalyticalUnavailable,
    analytical_jacobian,
    discrete_map,
    force_loop_margin,
    max_stable_dt,
    rk4_discrete_map,
)
from ppp_pin.theory.loop import ClosedLoop, config_loop, covers, numerical_jacobian
from ppp_pin.theory.response import Analysis, analyze_loop, overshoot
from ppp_pin.theory.runs import Beside, html, of_run

__all__ = [
    "OVERSHOOT_TOLERANCE",
    "SETTLING_BAND",
    "SETTLING_TOLERANCE",
    "Analysis",
    "AnalyticalUnavailable",
    "Beside",
    "ClosedLoop",
    "Comparison",
    "Gains",
    "analytical_jacobian",
    "analyze_loop",
    "compare",
    "config_loop",
    "covers",
    "discrete_map",
    "force_loop_margin",
    "html",
    "max_stable_dt",
    "numerical_jacobian",
    "of_run",
    "overshoot",
    "pd_gains",
    "rk4_discrete_map",
    "task_pd_gains",
]
