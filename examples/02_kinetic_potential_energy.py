"""Report section 2: kinetic and potential energy of the PPP's links.

The symbolic model is derived from the robot's chain: the joint placements and the masses
and centres of mass that the URDF holds (rho = 8000 kg/m^3 times the report's volumes).

Run: python examples/02_kinetic_potential_energy.py
"""

import numpy as np

import ppp_pin
from ppp_pin import dynamics, symbolic
from ppp_pin.symbolic import to_text

model = symbolic.derive()

print("2.1 Kinetic energy")
for i, (link, mass) in enumerate(zip(model.links, model.masses), start=1):
    print(f"  m{i} = {float(mass):g} kg ({link})")
for i, (p, J) in enumerate(zip(model.com_positions, model.J_P), start=1):
    print(f"p_l{i} = {to_text(p.T)}^T")
    print(f"J_P{i} =\n{to_text(J)}")
print(f"B = sum m_i J_Pi^T J_Pi =\n{to_text(model.B)}")
print(f"T = {to_text(model.T)}")

print("\n2.2 Potential energy, g0 = (0, 0, -9.81) m/s^2")
print(f"U = -sum m_i g0^T p_li = {to_text(model.U)}")

robot = ppp_pin.load_robot()
q, dq = np.array([0.1, -0.05, 0.15]), np.array([0.2, -0.1, 0.3])
print(f"\nPinocchio at q = {q} m, dq = {dq} m/s:")
print(f"  T = {dynamics.kinetic_energy(robot, q, dq):.6f} J")
print(f"  U = {dynamics.potential_energy(robot, q):.6f} J")
