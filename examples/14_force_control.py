"""Report section 14: force control with an inner position loop.

f_d = 1 N along y against the plane y_r = 0.3 m: at rest f_e = f_d and K x_e = K x_r + f_d
(figure 31, drawn component by component in the PNG).

Run: python examples/14_force_control.py [OUT_DIR]
It writes NAME.npz, .json and .png into OUT_DIR (default ./examples-out).
"""

import sys

import numpy as np

from ppp_pin import experiments

np.set_printoptions(precision=5, suppress=True)
out = sys.argv[1] if len(sys.argv) > 1 else "examples-out"

result = experiments.run("force_control")
result.save(out)
metrics = result.summary()["metrics"]
print(
    f"x_e = {result.sim.x[-1]} m, f_e = {result.sim.h_e[-1]} N, "
    f"f_d = {result.sim.signals['f_d'][-1]} N"
)
print(
    f"{metrics['identity']}: {np.array(metrics['identity_lhs_steady'])} = "
    f"{np.array(metrics['identity_rhs_steady'])}"
)
