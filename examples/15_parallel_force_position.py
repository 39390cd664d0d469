"""Report section 15: parallel force/position control.

f_d = 1 N along y (plane y_r = 0.3 m), x_d = 0.3 m along x and 0.1 m along z: the force is
regulated along the constrained direction, the position along the free ones (figure 35).

Run: python examples/15_parallel_force_position.py [OUT_DIR]
It writes NAME.npz, .json and .png into OUT_DIR (default ./examples-out).
"""

import sys

import numpy as np

from ppp_pin import experiments

np.set_printoptions(precision=5, suppress=True)
out = sys.argv[1] if len(sys.argv) > 1 else "examples-out"

result = experiments.run("parallel_force_position")
result.save(out)
metrics = result.summary()["metrics"]
print(
    f"x_e = {result.sim.x[-1]} m, x_d = {result.sim.signals['x_d'][-1]} m, "
    f"f_e = {result.sim.h_e[-1]} N"
)
print(
    f"{metrics['identity']}: {np.array(metrics['identity_lhs_steady'])} = "
    f"{np.array(metrics['identity_rhs_steady'])}"
)
