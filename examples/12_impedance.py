"""Report section 12: impedance control with the measured force.

Splines through x = (0.2, 0.25, 0.3, 0.3, 0.3, 0.3), y = (0.2, 0.22, 0.25, ...),
z = (0.2502, 0.22, 0.3, ...) m; plane at y_r = 0.26 m (free) and 0.23 m (contact).

Run: python examples/12_impedance.py [OUT_DIR]
It writes NAME.npz, .json and .png into OUT_DIR (default ./examples-out).
"""

import sys

import numpy as np

from ppp_pin import experiments

np.set_printoptions(precision=5, suppress=True)
out = sys.argv[1] if len(sys.argv) > 1 else "examples-out"

for name in ("impedance_free", "impedance_contact"):
    result = experiments.run(name)
    result.save(out)
    metrics = result.summary()["metrics"]
    print(
        f"{name}: x_e = {result.sim.x[-1]} m (theory {np.array(metrics['predicted_steady_x_e'])}),"
        f" f_e = {metrics['steady_force']:.4f} N"
    )
