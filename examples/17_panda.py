"""Beyond the report: the toolkit on a 7-DoF Panda of example-robot-data.

Operational inverse dynamics on a pose task with the null-space posture term
tau = B J_A# (a - dJ_A dq) + n + (I - J_A^T J_A#^T) tau_0,
J_A# = B^-1 J_A^T (J_A B^-1 J_A^T)^-1, tau_0 = -K_null (q - q_posture) - D_null dq,
then force control with an inner position loop pressing on a table: f_e -> f_d.

Run: python examples/17_panda.py [OUT_DIR]
It writes NAME.npz, .json and .png into OUT_DIR (default ./examples-out).
"""

import sys

import numpy as np

from ppp_pin import experiments

np.set_printoptions(precision=6, suppress=True)
out = sys.argv[1] if len(sys.argv) > 1 else "examples-out"

pose = experiments.run("panda_operational_inverse_dynamics")
pose.save(out)
m = pose.metrics
print(f"panda_operational_inverse_dynamics: max |p_d - p| = {m['max_abs_position_error']} m")
print(f"  max |phi_d - phi| = {m['max_abs_orientation_error']} rad (ZYZ)")
print(
    f"  |q - q_posture| from {m['posture_distance_start']:.4f} to "
    f"{m['posture_distance_final']:.4f} rad (null-space posture term)"
)

force = experiments.run("panda_force_control")
force.save(out)
m = force.metrics
print(f"panda_force_control: steady f_e = {m['steady_force']:.5f} N, f_d = {m['desired_force']} N")
print(
    f"  steady x_e along n = {m['steady_x_e_along_n']:.6f} m, theory n.x_r + f_d/K = "
    f"{m['predicted_steady_x_e_along_n']:.6f} m"
)
