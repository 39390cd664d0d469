"""Report section 8: Slotine-Li adaptive control of the 1-DoF link, and of the PPP.

Plant I ddq + F dq + G sin q = tau, regressor Y = [ddq_r, dq_r, sin q], theta = [I, F, G],
tau = Y theta_hat + KD sigma, d(theta_hat)/dt = Gamma Y^T sigma, reference sin(2 t) rad,
theta_hat(0) = 0.8 theta.

Run: python examples/08_adaptive.py [OUT_DIR]
It writes NAME.npz, .json and .png into OUT_DIR (default ./examples-out).
"""

import sys

import numpy as np

from ppp_pin import experiments

np.set_printoptions(precision=4, suppress=True)
out = sys.argv[1] if len(sys.argv) > 1 else "examples-out"

runs = (("adaptive_1dof", {}), ("adaptive_1dof", {"offset": 0.5}), ("adaptive_ppp", {}))
for name, overrides in runs:
    result = experiments.run(name, **overrides)
    metrics = result.metrics
    print(f"{name} {overrides or ''}: parameters {result.controller['parameters']}")
    print(f"  theta     = {metrics['theta']}")
    print(
        f"  theta_hat = {metrics['theta_hat_final']} (relative error "
        f"{metrics['parameter_error_relative']})"
    )
    print(f"  max |q_d - q| over the last 2 s = {metrics['max_abs_error_last_2s']}")
    print(f"  excitation eigenvalues = {metrics['excitation_eigenvalues']}")
    if not overrides:
        print(f"  scope: {result.save(out)['png']}")
