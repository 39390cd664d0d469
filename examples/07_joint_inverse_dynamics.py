"""Report section 7: joint-space inverse dynamics control on cubic splines.

tau = B(q) [ddq_d + Kd (dq_d - dq) + Kp (q_d - q)] + n(q, dq) through the report's waypoints
qk1 = [0, 0.1, 0.2], qk2 = [0, 0.1, 0.2], qk3 = [0, -0.1, -0.2] m (figure 9), then with a law
whose model has 80 % of the link masses (figure 10).

Run: python examples/07_joint_inverse_dynamics.py [OUT_DIR]
It writes NAME.npz, .json and .png into OUT_DIR (default ./examples-out).
"""

import sys

import numpy as np

from ppp_pin import experiments

np.set_printoptions(precision=5, suppress=True)
out = sys.argv[1] if len(sys.argv) > 1 else "examples-out"

for name in ("joint_inverse_dynamics", "joint_inverse_dynamics_mismatch"):
    result = experiments.run(name)
    paths = result.save(out)
    print(f"{name}: max |q_d - q| = {result.metrics['max_abs_tracking_error']} m")
    print(
        f"  final error = {result.metrics['final_error']} m, model mismatch: "
        f"{None if result.model_mismatch is None else result.model_mismatch['mass_scale']}"
    )
    for event in result.sim.limit_events:
        print(
            f"  {event.joint} beyond its {event.side} limit {event.limit} m "
            f"(worst {event.worst_value:.4f} m)"
        )
    print(f"  scope: {paths['png']}")

# The report's waypoints take d2 past 0.1498 m; against rigid end stops it halts there.
stopped = experiments.run("joint_inverse_dynamics", joint_limits="stop")
print(f"with end stops: final q = {stopped.sim.q[-1]} m")
