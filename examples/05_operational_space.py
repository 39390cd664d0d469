"""Report section 5: the dynamic model in the operational space (position task).

B_A(x) xdd + C_A(x, xd) xd + g_A(x) = u - u_e, with
B_A = (J_A B^-1 J_A^T)^-1, C_A xd = B_A J_A B^-1 C qd - B_A dJ_A qd, g_A = B_A J_A B^-1 g.

Run: python examples/05_operational_space.py
"""

import numpy as np

import ppp_pin
from ppp_pin import dynamics, symbolic
from ppp_pin.symbolic import to_text

np.set_printoptions(precision=4, suppress=True)


def tidy(array):
    """Round-off such as -4e-16 printed as 0."""
    return np.round(array, 12) + 0.0


robot = ppp_pin.load_robot()
q, dq = np.array([0.1, -0.05, 0.15]), np.array([0.2, -0.1, 0.3])

ops = dynamics.operational_space(robot, q, dq)
print(f"5.2 Operational space model (Pinocchio, position task) at q = {q} m")
print(f"J_A =\n{tidy(ops.J_A)}")
print(f"B_A =\n{tidy(ops.B_A)}")
print(f"C_A xd = {tidy(ops.C_A_xdot)}")
print(f"g_A = {tidy(ops.g_A)}")
ddx = np.array([1.0, 0.5, -0.2])
print(f"u(xdd = {ddx} m/s^2, u_e = 0) = {tidy(ops.u(ddx))} N")

model = symbolic.derive()
print(f"\nSymbolically, u = B_A xdd + C_A xd + g_A + u_e =\n{to_text(model.u)}")
