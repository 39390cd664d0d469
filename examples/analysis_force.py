"""Closed-loop analysis of force control (report §14) and parallel force/position (§15).

At rest f_e = f_d: n.x_e = n.x_r + f_d / K. In contact the loop along the normal is the cubic
M_d s^3 + K_D s^2 + K_P (1 + K_F K) s + K_P K_I K; the outer force loop L(s) = C_F(s) P(s)
has the printed gain and phase margins (python-control's `margin`).

Run: python examples/analysis_force.py [OUT_DIR]
"""

import sys
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

from ppp_pin import analysis, experiments
from ppp_pin.theory.plot import pole_plot, prediction_plot

out = Path(sys.argv[1] if len(sys.argv) > 1 else "examples-out")
out.mkdir(parents=True, exist_ok=True)

config = experiments.config("force_control")
K = config.stiffness
cubic = np.roots([config.Md, config.Kd, config.Kp * (1 + config.Kf * K), config.Kp * config.Ki * K])
print(f"roots of the contact cubic: {np.round(cubic, 3).tolist()}")
for name in ("force_control", "parallel_force_position"):
    print(analysis.analyze(name).summary())

overrides = {"rest_position": (0.2, 0.1995, 0.2502), "torque_limit": 1e9}  # starts in contact
report = analysis.analyze("force_control", **overrides)
run = experiments.run("force_control", **overrides)
print(f"force_control started in contact: {analysis.compare(report, run).summary()}")
figure, axes = plt.subplots(1, 3, figsize=(13, 3.4))
pole_plot(report, axes[:2])
prediction_plot(report, run, axes[2])
figure.tight_layout()
figure.savefig(out / "analysis_force.png", dpi=90)
print(f"figure: {out / 'analysis_force.png'}")
