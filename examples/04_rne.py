"""Report section 4: B, C dq and g recovered from the recursive Newton-Euler algorithm.

g = tau(q, 0, 0); C dq = tau(q, dq, 0) - g; column i of B = tau(q, 0, e_i) - g.

Run: python examples/04_rne.py
"""

import numpy as np

import ppp_pin
from ppp_pin import dynamics

np.set_printoptions(precision=4, suppress=True)


def tidy(array):
    """Round-off such as -4e-16 printed as 0."""
    return np.round(array, 12) + 0.0


robot = ppp_pin.load_robot()
q, dq = np.array([0.1, -0.05, 0.15]), np.array([0.2, -0.1, 0.3])

rne = dynamics.rne_model(robot, q, dq)
print(f"4.2 RNE formulation at q = {q} m, dq = {dq} m/s")
print(f"B =\n{tidy(rne.B)}")
print(f"C dq = {tidy(rne.C_dq)}")
print(f"g = {tidy(rne.g)}")
for i in range(robot.nv):
    terms = [f"{rne.B[i, j]:.4f} dd{j + 1}" for j in range(robot.nv) if abs(rne.B[i, j]) > 1e-12]
    constant = rne.C_dq[i] + rne.g[i]
    if abs(constant) > 1e-12:
        terms.append(f"{constant:.4f}")
    print(f"tau_{i + 1} = {' + '.join(terms)}")

print("\nSame as CRBA, the Coriolis matrix and the generalized gravity:")
print(f"  B:    {np.allclose(rne.B, dynamics.mass_matrix(robot, q))}")
print(f"  C dq: {np.allclose(rne.C_dq, dynamics.coriolis_matrix(robot, q, dq) @ dq)}")
print(f"  g:    {np.allclose(rne.g, dynamics.gravity(robot, q))}")
