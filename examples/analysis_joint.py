"""Closed-loop analysis of the joint-space laws (report §6-7) beside their scopes.

For each experiment: the equilibrium the theory predicts, the modes (omega_n, zeta, time
constant) of the loop linearised there, the sampled loop's spectral radius and largest stable
step, then a run, predicted vs measured 2 % settling time and overshoot. The report's runs
saturate at 50 N at the start (the linear prediction then does not hold: `valid` is False and
says so), so each is also run without the limit, where the prediction must agree.

Run: python examples/analysis_joint.py [OUT_DIR]
"""

import sys
from pathlib import Path

import matplotlib.pyplot as plt

from ppp_pin import analysis, experiments
from ppp_pin.theory.plot import pole_plot, prediction_plot

out = Path(sys.argv[1] if len(sys.argv) > 1 else "examples-out")
out.mkdir(parents=True, exist_ok=True)
NAMES = ("joint_pd_gravity", "joint_pd_no_gravity", "joint_inverse_dynamics_mismatch")
UNSATURATED = {"torque_limit": 1e9}

figure, axes = plt.subplots(len(NAMES), 3, figsize=(13, 3.2 * len(NAMES)))
for row, name in zip(axes, NAMES):
    report = analysis.analyze(name)
    print(report.summary())
    print(f"  vs the report's run: {analysis.compare(report, experiments.run(name)).summary()}")
    free = analysis.analyze(name, **UNSATURATED)
    run = experiments.run(name, **UNSATURATED)
    print(f"  without saturation: {analysis.compare(free, run).summary()}")
    pole_plot(free, row[:2])
    prediction_plot(free, run, row[2])
figure.tight_layout()
figure.savefig(out / "analysis_joint.png", dpi=90)
print(f"figure: {out / 'analysis_joint.png'}")
