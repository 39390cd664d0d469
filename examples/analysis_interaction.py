"""Closed-loop analysis of compliance, impedance and admittance control (report §11-13).

In contact the environment's stiffness K enters the loop: along the normal the robot's K_P
and K are springs in series, x_e = (K_P x_d + K x_r)/(K_P + K), and the contact mode of each
axis is a root of B_A,ii s^2 + K_D s + K_P + K n_i^2. The report's runs start out of contact
(contact switching: `valid` is False); each is also run with the plane moved so that the end
effector starts in contact, with a set point, and without the torque limit.

Run: python examples/analysis_interaction.py [OUT_DIR]
"""

import sys
from pathlib import Path

import matplotlib.pyplot as plt

from ppp_pin import analysis, experiments
from ppp_pin.theory.plot import pole_plot, prediction_plot

out = Path(sys.argv[1] if len(sys.argv) > 1 else "examples-out")
out.mkdir(parents=True, exist_ok=True)
SET_POINT = {
    "times": (0.0, 1.0),
    "x_waypoints": (0.3, 0.3),
    "y_waypoints": (0.25, 0.25),
    "z_waypoints": (0.3, 0.3),
}
IN_CONTACT = {
    "compliance_contact": {"rest_position": (0.3, 0.19, 0.3)},
    "impedance_contact": {"rest_position": (0.2, 0.19, 0.2502), **SET_POINT},
    "admittance_contact": {"rest_position": (0.2, 0.19, 0.2502), **SET_POINT},
}

figure, axes = plt.subplots(len(IN_CONTACT), 3, figsize=(13, 3.2 * len(IN_CONTACT)))
for row, (name, overrides) in zip(axes, IN_CONTACT.items()):
    print(analysis.analyze(name).summary())
    overrides = {**overrides, "torque_limit": 1e9}
    report = analysis.analyze(name, **overrides)
    run = experiments.run(name, **overrides)
    print(
        f"  started in contact, set point, no saturation: {analysis.compare(report, run).summary()}"
    )
    pole_plot(report, row[:2])
    prediction_plot(report, run, row[2])
figure.tight_layout()
figure.savefig(out / "analysis_interaction.png", dpi=90)
print(f"figure: {out / 'analysis_interaction.png'}")
