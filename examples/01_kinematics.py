"""Report section 1: DH table, direct, inverse and differential kinematics of the PPP.

Run: python examples/01_kinematics.py
"""

import numpy as np

import ppp_pin
from ppp_pin import kinematics

np.set_printoptions(precision=4, suppress=True)


def tidy(array):
    """Round-off such as -4e-16 printed as 0."""
    return np.round(array, 12) + 0.0


robot = ppp_pin.load_robot()

print("1.2 DH table (theta, alpha, a, d)")
for row in kinematics.dh_table():
    print(f"  {row.name}: {row.theta:+.4f} {row.alpha:+.4f} {row.a:g} {row.d_text}")

q = np.array([0.1, -0.05, 0.15])  # d1, d2, d3 [m]
print(f"\n1.3 Direct kinematics at q = {q} m")
for name, T in kinematics.frame_transforms(robot, q).items():
    print(f"{name} =\n{tidy(T)}")

target = np.array([0.3, 0.1, 0.3])  # x, y, z [m]
q_ik = kinematics.inverse(robot, target)
print(f"\n1.4 Inverse kinematics of x = {target}: d1 = x - 0.2, d2 = z - 0.2502, d3 = y - 0.2")
print(f"  q = {tidy(q_ik)}, forward(q) = {tidy(kinematics.forward(robot, q_ik)[:3, 3])}")
R_E = kinematics.forward(robot, q)[:3, :3]
for branch in (1, -1):
    angles = kinematics.euler_zyz(R_E, branch=branch)
    rebuilt = np.allclose(kinematics.rotation_zyz(angles), R_E)
    print(f"  ZYZ angles, branch {branch:+d}: {angles / np.pi} pi (rebuild R_E: {rebuilt})")

print("\n1.5 Differential kinematics: geometric and analytical (ZYZ) Jacobians")
print(f"J =\n{tidy(kinematics.geometric_jacobian(robot, q))}")
print(f"J_A =\n{tidy(kinematics.analytical_jacobian(robot, q))}")
