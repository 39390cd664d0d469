"""Beyond the report: the toolkit on a 6-DoF UR5 of example-robot-data.

Joint-space inverse dynamics, operational inverse dynamics on a pose task (position and ZYZ
angles), and impedance control against a wall, all with the URDF effort limits. Prints the
tracking errors and, for the wall, the contact balance K_P (x_d - x_e) = K (x_e - x_r)
along the normal, from the gains recorded in the result.

Run: python examples/16_ur5.py [OUT_DIR]
It writes NAME.npz, .json and .png into OUT_DIR (default ./examples-out).
"""

import sys

import numpy as np

from ppp_pin import experiments

np.set_printoptions(precision=6, suppress=True)
out = sys.argv[1] if len(sys.argv) > 1 else "examples-out"

joint = experiments.run("ur5_joint_inverse_dynamics")
joint.save(out)
print(f"ur5_joint_inverse_dynamics: max |q_d - q| = {joint.metrics['max_abs_tracking_error']} rad")

pose = experiments.run("ur5_operational_inverse_dynamics")
pose.save(out)
print(
    f"ur5_operational_inverse_dynamics: max |p_d - p| = {pose.metrics['max_abs_position_error']} m"
)
print(f"  max |phi_d - phi| = {pose.metrics['max_abs_orientation_error']} rad (ZYZ)")
print(
    f"  min |sin theta| = {pose.metrics['min_abs_sin_theta']:.3f}, damped on "
    f"{100 * pose.metrics['damped_fraction']:.1f}% of the samples"
)

wall = experiments.run("ur5_impedance_contact")
wall.save(out)
n = np.asarray(wall.environment["normal"])
K = wall.environment["stiffness"]
Kp = float(n @ np.asarray(wall.controller["Kp"])[:3, :3] @ n)
x_d = float(n @ wall.sim.signals["x_d"][-1, :3])
x_r = float(n @ np.asarray(wall.environment["rest_position"]))
theory = (Kp * x_d + K * x_r) / (Kp + K)
print(
    f"ur5_impedance_contact: steady x_e along n = {wall.metrics['steady_x_e_along_n']:.6f} m, "
    f"theory (Kp x_d + K x_r)/(Kp + K) = {theory:.6f} m"
)
print(
    f"  steady force = {wall.metrics['steady_force']:.4f} N, theory K (x_e - x_r) = "
    f"{K * (theory - x_r):.4f} N"
)
