"""Report section 11: compliance control against an elastic plane along y.

x_d = (0.3, 0.5, 0.3) m; plane at y_r = 0.51 m (no contact) and 0.4 m (contact), K = 1000 N/m.
The report's set-up drives d3 beyond its 0.2 m limit: the runs record the excursion
(joint_limits='record'); a variant moved inside the limits shows the same balance.

Run: python examples/11_compliance.py [OUT_DIR]
It writes NAME.npz, .json and .png into OUT_DIR (default ./examples-out).
"""

import sys

import numpy as np

from ppp_pin import experiments

np.set_printoptions(precision=5, suppress=True)
out = sys.argv[1] if len(sys.argv) > 1 else "examples-out"

runs = {
    "compliance_free": experiments.run("compliance_free"),
    "compliance_contact": experiments.run("compliance_contact"),
    "compliance_contact, inside the limits": experiments.run(
        "compliance_contact",
        x_d=(0.3, 0.35, 0.3),
        rest_position=(0.3, 0.3, 0.3),
        joint_limits="error",
    ),
}
for label, result in runs.items():
    if label in experiments.names():
        result.save(out)
    summary = result.summary()
    Kp, K = summary["controller"]["Kp"][1][1], summary["environment"]["stiffness"]
    y_d, y_r = result.config.x_d[1], summary["environment"]["rest_position"][1]
    balance = (Kp * y_d + K * y_r) / (Kp + K) if y_d > y_r else y_d
    print(
        f"{label}: x_e = {result.sim.x[-1]} m, theory y_e = {balance:.6f} m, "
        f"f_e = {result.sim.h_e[-1, 1]:.4f} N"
    )
    for event in summary["limit_events"]:
        print(
            f"  limit: {event['joint']} reached {event['worst_value']:.4f} "
            f"(limit {event['limit']:g})"
        )
