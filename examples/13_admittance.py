"""Report section 13: admittance control with the compliant frame integrated in the controller.

y waypoints (0.2, 0.22, 0.3, ...) m; plane at y_r = 0.31 m (free) and 0.26 m (contact).
At rest the compliant frame x_t and the end effector coincide.

Run: python examples/13_admittance.py [OUT_DIR]
It writes NAME.npz, .json and .png into OUT_DIR (default ./examples-out).
"""

import sys

import numpy as np

from ppp_pin import experiments

np.set_printoptions(precision=5, suppress=True)
out = sys.argv[1] if len(sys.argv) > 1 else "examples-out"

for name in ("admittance_free", "admittance_contact"):
    result = experiments.run(name)
    result.save(out)
    metrics = result.summary()["metrics"]
    print(
        f"{name}: x_e = {result.sim.x[-1]} m, x_t = {result.sim.signals['x_t'][-1]} m, "
        f"theory {np.array(metrics['predicted_steady_x_e'])}, f_e = {metrics['steady_force']:.4f} N"
    )
