"""Report section 9: operational-space PD control with and without gravity compensation.

From x_0 = (0.2, 0.2, 0.2502) m to x_d = (0.3, 0.3, 0.3) m, torques saturated at ±50 N.
Without g(q) the end effector settles g_A,z / K_P,z below x_d along z.

Run: python examples/09_operational_pd.py [OUT_DIR]
It writes NAME.npz, .json and .png into OUT_DIR (default ./examples-out).
"""

import sys

import numpy as np

from ppp_pin import dynamics, experiments, load_robot

np.set_printoptions(precision=5, suppress=True)
out = sys.argv[1] if len(sys.argv) > 1 else "examples-out"
robot = load_robot()

for name in ("operational_pd_gravity", "operational_pd_no_gravity"):
    result = experiments.run(name)
    result.save(out)
    Kp = np.array(result.summary()["controller"]["Kp"])
    print(f"{name}: final x_e = {result.sim.x[-1]} m, x_d = {np.array(result.config.x_d)} m")
    if not result.config.gravity_compensation:
        g_A = dynamics.operational_space(robot, result.sim.q[-1], np.zeros(3)).g_A
        offset = g_A[2] / Kp[2, 2]
        print(
            f"  z short of x_d by {result.config.x_d[2] - result.sim.x[-1, 2]:.6f} m, "
            f"g_A,z / Kp,z = {offset:.6f} m"
        )
    for note in result.notes:
        print(f"  note: {note}")
