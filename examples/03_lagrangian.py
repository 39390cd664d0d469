"""Report section 3: the equation of motion by the Lagrangian formulation (sympy).

tau_i = sum_j b_ij qdd_j + sum_jk c_ijk qd_k qd_j + g_i, with the Christoffel symbols
c_ijk = 1/2 (db_ij/dq_k + db_ik/dq_j - db_jk/dq_i).

Run: python examples/03_lagrangian.py
"""

import numpy as np

import ppp_pin
from ppp_pin import dynamics, symbolic
from ppp_pin.symbolic import to_text

model = symbolic.derive()
print("3.2 Lagrangian formulation: B(q) qdd + C(q, qd) qd + g(q) = tau")
print(f"B =\n{to_text(model.B)}")
print(f"C =\n{to_text(model.C)}")
print(f"g =\n{to_text(model.g)}")
print(f"tau =\n{to_text(model.tau)}")
print(f"rotational part of B (J_Oi = 0 for a PPP) =\n{to_text(model.B_rotational)}")

robot = ppp_pin.load_robot()
q, dq, ddq = np.array([0.1, -0.05, 0.15]), np.array([0.2, -0.1, 0.3]), np.array([1.0, 2.0, -1.0])
values = {**dict(zip(model.q, q)), **dict(zip(model.dq, dq)), **dict(zip(model.ddq, ddq))}
tau_symbolic = np.array(model.tau.subs(values).evalf(), dtype=float).ravel()
print(f"\nAt qdd = {ddq} m/s^2: symbolic tau = {tau_symbolic} N")
print(f"                    RNEA tau     = {dynamics.inverse_dynamics(robot, q, dq, ddq)} N")
