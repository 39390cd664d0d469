"""Control laws of report sections 6-15.

Each law is a small frozen class: gains given keyword-only at construction (validated:
symmetric, non-negative), one method that returns joint torques for a state and a reference,
and the law's equation in its docstring. Beside the torque, what the closed-loop analysis
needs of the law: its ``torque_derivatives`` in closed form (:mod:`ppp_pin.control.linear`),
its ``equilibrium`` and, where it has them, its ``error_dynamics`` and internal
``loop_states``. A law is bound to its reference trajectory by a controller object that
:func:`ppp_pin.sim.simulate` calls once per sample.
"""

from ppp_pin.control.gains import gain_matrix

__all__ = ["gain_matrix"]
