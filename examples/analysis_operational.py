"""Closed-loop analysis of the operational-space laws (report §9-10) beside their scopes.

Without gravity compensation the equilibrium is Kp (x_d - x_e) = g_A: z settles g_A,z / Kp,z
below x_d,z. Inverse dynamics tracks a spline: its error obeys e'' + Kd e' + Kp e = 0, and the
loop is analysed at the spline's final set point.

Run: python examples/analysis_operational.py [OUT_DIR]
"""

import sys
from pathlib import Path

import matplotlib.pyplot as plt

from ppp_pin import analysis, experiments
from ppp_pin.theory.plot import pole_plot, prediction_plot

out = Path(sys.argv[1] if len(sys.argv) > 1 else "examples-out")
out.mkdir(parents=True, exist_ok=True)
NAMES = ("operational_pd_gravity", "operational_pd_no_gravity", "operational_inverse_dynamics")
UNSATURATED = {"torque_limit": 1e9}

figure, axes = plt.subplots(len(NAMES), 3, figsize=(13, 3.2 * len(NAMES)))
for row, name in zip(axes, NAMES):
    report = analysis.analyze(name, **UNSATURATED)
    run = experiments.run(name, **UNSATURATED)
    print(report.summary())
    print(f"  without saturation: {analysis.compare(report, run).summary()}")
    pole_plot(report, row[:2])
    prediction_plot(report, run, row[2])
figure.tight_layout()
figure.savefig(out / "analysis_operational.png", dpi=90)
print(f"figure: {out / 'analysis_operational.png'}")
