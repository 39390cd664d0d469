"""Closed-loop analysis of Slotine-Li adaptive control (report §8), estimate frozen.

The analysis freezes the estimate at the true parameters (the ideal-adaptation loop): then
B s_dot + (F + K_D) s = 0 and e_dot + Lambda e = s, so the modes are -Lambda and
-(F + K_D)/B per joint. In the run the estimate moves and the reference is a sinusoid, so the
prediction is indicative only (`valid` is False, with both reasons).

Run: python examples/analysis_adaptive.py [OUT_DIR]
"""

from ppp_pin import analysis, experiments
from ppp_pin.control.adaptive import LinkRegressor
from ppp_pin.robot import load_robot, urdf_path

report = analysis.analyze("adaptive_1dof")
print(report.summary())
config = experiments.config("adaptive_1dof")
inertia, damping, _ = LinkRegressor.true_parameters(load_robot(urdf_path("link1dof")))
sigma_pole = -(damping + config.KD) / inertia
print(f"expected modes: -Lambda = {-config.Lambda:.4f}, -(F + K_D)/I = {sigma_pole:.4f}")
