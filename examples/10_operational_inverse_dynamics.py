"""Report section 10: operational-space inverse dynamics control.

Cubic splines per axis through x = (0.2, 0.25, 0.3), y = (0.2, 0.1, 0.2),
z = (0.2502, 0.2, 0.1) m with zero end velocities; the error stays at the sampling level.

Run: python examples/10_operational_inverse_dynamics.py [OUT_DIR]
It writes NAME.npz, .json and .png into OUT_DIR (default ./examples-out).
"""

import sys

import numpy as np

from ppp_pin import experiments

np.set_printoptions(precision=5, suppress=True)
out = sys.argv[1] if len(sys.argv) > 1 else "examples-out"

result = experiments.run("operational_inverse_dynamics")
result.save(out)
metrics = result.summary()["metrics"]
print(f"final x_e = {result.sim.x[-1]} m")
print(f"RMS tracking error = {np.array(metrics['rms_tracking_error'])} m")
print(f"max |tracking error| = {np.array(metrics['max_abs_tracking_error'])} m")
