"""Report sections 6-7: joint-space PD with gravity compensation and inverse dynamics."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ppp_pin.control.joint import JointPD, JointTracking
from ppp_pin.experiments._base import ExperimentResult, ExperimentSpec, RunConfig
from ppp_pin.robot import load_robot
from ppp_pin.sim import simulate
from ppp_pin.trajectory import Constant

__all__ = ["JointPDConfig", "default_config", "run"]


@dataclass(frozen=True)
class JointPDConfig(RunConfig):
    """§6: from q0 = 0 to the set point q_d = (0.1, 0.1, 0.15) m (report figures 4, 5).

    Gains: Kp = 400 N/m and Kd = 80 N s/m on every joint. With B = diag(7.76, 4.88, 2.0) kg
    the closed loop of joint i, b_i q̈ + Kd q̇ + Kp q = Kp q_d, has ω_n = √(Kp/b_i) =
    7.2-14.1 rad/s and damping ζ = Kd / (2 √(Kp b_i)) = 0.72-1.41: no overshoot to speak of,
    settled within 1.5 s, and the initial demand Kp |q_d| ≤ 60 N is briefly saturated at 50 N
    on joint 3 only (recorded in the result).
    """

    duration: float = 3.0
    q_d: tuple[float, ...] = (0.1, 0.1, 0.15)
    Kp: float = 400.0
    Kd: float = 80.0
    gravity_compensation: bool = True


def default_config(name: str) -> RunConfig:
    if name == "joint_pd_gravity":
        return JointPDConfig()
    if name == "joint_pd_no_gravity":
        return JointPDConfig(gravity_compensation=False)
    raise KeyError(name)


def run(spec: ExperimentSpec, config: RunConfig) -> ExperimentResult:
    robot = load_robot()
    assert isinstance(config, JointPDConfig)
    law = JointPD(
        model=robot,
        Kp=config.Kp,
        Kd=config.Kd,
        gravity_compensation=config.gravity_compensation,
    )
    controller = JointTracking(law=law, reference=Constant(config.q_d))
    sim = simulate(robot, controller, np.zeros(robot.nq), **config.sim_kwargs())
    error = np.asarray(config.q_d) - sim.q[-1]
    return ExperimentResult(
        spec=spec,
        robot=robot.name,
        sim=sim,
        controller=law.gains(),
        config=config,
        metrics={"final_error": error, "final_error_norm": float(np.linalg.norm(error))},
    )
