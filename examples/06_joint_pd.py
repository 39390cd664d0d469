"""Report section 6: joint-space PD control, with and without gravity compensation.

tau = g(q) + Kp (q_d - q) - Kd dq, from q = 0 to q_d = (0.1, 0.1, 0.15) m (figures 4-5), then a
sinusoidal reference inside the joint limits (figure 6).

Run: python examples/06_joint_pd.py [OUT_DIR]
It writes NAME.npz, .json and .png into OUT_DIR (default ./examples-out).
"""

import sys

import numpy as np

from ppp_pin import dynamics, experiments, load_robot

np.set_printoptions(precision=4, suppress=True)
out = sys.argv[1] if len(sys.argv) > 1 else "examples-out"
robot = load_robot()

results = {}
for name in ("joint_pd_gravity", "joint_pd_no_gravity", "joint_pd_sine"):
    result = results[name] = experiments.run(name)
    paths = result.save(out)
    print(f"{name}: final q = {result.sim.q[-1]} m, final error = {result.metrics['final_error']}")
    print(f"  peak |tau| = {result.metrics['peak_abs_tau']} N, saturated: {result.sim.saturated}")
    print(f"  scope: {paths['png']}")

# Without compensation d2 settles short by g2 / Kp2 (the PD spring holds the link's weight).
no_gravity = results["joint_pd_no_gravity"]
g2 = dynamics.gravity(robot, np.zeros(3))[1]
Kp2 = no_gravity.controller["Kp"][1, 1]
print(f"predicted sag g2 / Kp2 = {g2:.4f} / {Kp2:.0f} = {g2 / Kp2:.5f} m")
print(f"simulated sag          = {no_gravity.config.q_d[1] - no_gravity.sim.q[-1, 1]:.5f} m")
