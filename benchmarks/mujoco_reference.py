"""MuJoCo references of the PPP under the same laws as ppp-pin's experiments.

Each reference is the loop a MuJoCo user would write with the controller in Python:

    mj_step1 -> tau = law(t, q, q̇) -> saturate to ±limit -> qfrc_applied = tau -> mj_step2

with MuJoCo's semi-implicit Euler at the experiment's step, logging q, q̇ and τ per step (one
row per sample, the final state included, as ppp_pin.sim does). The laws use MuJoCo's own
quantities after mj_step1: ``qfrc_bias`` (= C(q, q̇) q̇ + g(q); C = 0 on the PPP, so it is g),
``mj_mulM`` / ``mj_fullM`` for B(q), ``mj_jacSite`` / ``mj_jacDot`` for J and J̇ (position
rows), ``site_xpos`` for x. Reference trajectories are ppp_pin's own objects (the same q_d(t)
the experiment uses), called once per sample, as a MuJoCo user's loop would (ppp_pin's binders
tabulate them once per run since aeb2bfd, through ``Controller.prepare``: part of the joint
ratios of a sine or spline reference, see README).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import mujoco
import numpy as np
from floors import captured_simulation

from ppp_pin.trajectory import Constant, CubicSpline, Sinusoid, Trajectory

MJCF = Path(__file__).resolve().parent / "ppp.xml"
LINK_MJCF = Path(__file__).resolve().parent / "link1dof.xml"


def load_model(disable_limits: bool = False, path: Path = MJCF) -> mujoco.MjModel:
    """The PPP of ``ppp.xml`` (or the model at ``path``); ``disable_limits`` for runs without
    end stops ("record")."""
    model = mujoco.MjModel.from_xml_path(str(path))
    if disable_limits:
        model.opt.disableflags |= mujoco.mjtDisableBit.mjDSBL_LIMIT
    return model


@dataclass(frozen=True)
class Log:
    """q, q̇, τ per sample, (N, nv), N = steps + 1."""

    q: np.ndarray
    dq: np.ndarray
    tau: np.ndarray


class JointPDLaw:
    """τ = g(q) + Kp (q_d − q) − Kd q̇ (report §6); g from qfrc_bias (C = 0 on the PPP)."""

    def __init__(self, Kp: float, Kd: float, reference: Trajectory, gravity: bool) -> None:
        self.Kp = Kp * np.eye(3)
        self.Kd = Kd * np.eye(3)
        self.reference = reference
        self.gravity = gravity

    def __call__(self, t: float, model: Any, data: Any) -> np.ndarray:
        q_d, _, _ = self.reference(t)
        tau = self.Kp @ (q_d - data.qpos) - self.Kd @ data.qvel
        if self.gravity:
            tau = tau + data.qfrc_bias
        return tau


class JointInverseDynamicsLaw:
    """τ = s [B(q) y + n(q, q̇)], y = q̈_d + Kd (q̇_d − q̇) + Kp (q_d − q) (report §7).

    ``mass_scale`` s is the law's model mismatch: scaling every mass and rotational inertia
    scales B, C and g alike, so the mismatched law is exactly s times the true one.
    """

    def __init__(self, Kp: float, Kd: float, reference: Trajectory, mass_scale: float) -> None:
        self.Kp = Kp * np.eye(3)
        self.Kd = Kd * np.eye(3)
        self.reference = reference
        self.scale = mass_scale
        self.By = np.zeros(3)

    def __call__(self, t: float, model: Any, data: Any) -> np.ndarray:
        q_d, dq_d, ddq_d = self.reference(t)
        y = ddq_d + self.Kd @ (dq_d - data.qvel) + self.Kp @ (q_d - data.qpos)
        mujoco.mj_mulM(model, data, self.By, y)
        return self.scale * (self.By + data.qfrc_bias)


class AdaptiveLaw:
    """The Slotine-Li law of an adaptive experiment (report §8), with its θ̂ (the law's state).

    The experiment's own ``SlotineLi`` (its regressor: the closed-form link or Pinocchio's
    joint torque regressor) and reference, called as a MuJoCo user reusing ppp-pin's law
    would: θ̂ advanced by forward Euler over the time since the last sample, then
    τ, θ̂̇ = law.torque(state, reference, θ̂) on a RobotState updated with MuJoCo's qpos, qvel.
    """

    def __init__(self, controller: Any, robot: Any) -> None:
        from ppp_pin.control.references import JointReference
        from ppp_pin.state import RobotState

        self.law = controller.law
        self.state = RobotState(robot, robot.neutral())
        self.make_reference = JointReference._make
        self.reference = controller.reference
        self.theta0 = np.array(controller.theta0, dtype=float)
        self.reset()

    def reset(self) -> None:
        self.theta_hat, self.rate, self.t = self.theta0.copy(), np.zeros_like(self.theta0), None

    def __call__(self, t: float, model: Any, data: Any) -> np.ndarray:
        if self.t is not None:
            self.theta_hat = self.theta_hat + (t - self.t) * self.rate
        self.t = t
        state = self.state.update(data.qpos, data.qvel, check=False)
        reference = self.make_reference(self.reference(t))
        tau, self.rate, _ = self.law.torque(state, reference, self.theta_hat)
        return tau


class OperationalPDLaw:
    """τ = g(q) + Jᵀ [Kp (x_d − x) − Kd J q̇] (report §9), position task at site "ee"."""

    def __init__(self, Kp: float, Kd: float, reference: Trajectory) -> None:
        self.Kp = Kp * np.eye(3)
        self.Kd = Kd * np.eye(3)
        self.reference = reference
        self.J = np.zeros((3, 3))

    def __call__(self, t: float, model: Any, data: Any) -> np.ndarray:
        x_d, _, _ = self.reference(t)
        mujoco.mj_jacSite(model, data, self.J, None, 0)
        x = data.site_xpos[0]
        force = self.Kp @ (x_d - x) - self.Kd @ (self.J @ data.qvel)
        return self.J.T @ force + data.qfrc_bias


class OperationalInverseDynamicsLaw:
    """τ = B J⁻¹ [ẍ_d + Kd (ẋ_d − J q̇) + Kp (x_d − x) − J̇ q̇] + n (report §10).

    Every step evaluates FK, J, J̇ (hence J̇ q̇), the full B (CRBA) and n: the operational
    step of the 10 s set-up.
    """

    def __init__(self, Kp: float, Kd: float, reference: Trajectory) -> None:
        self.Kp = Kp * np.eye(3)
        self.Kd = Kd * np.eye(3)
        self.reference = reference
        self.J = np.zeros((3, 3))
        self.J_dot = np.zeros((3, 3))
        self.B = np.zeros((3, 3))

    def __call__(self, t: float, model: Any, data: Any) -> np.ndarray:
        x_d, dx_d, ddx_d = self.reference(t)
        body = model.site_bodyid[0]
        x = data.site_xpos[0]
        mujoco.mj_jacSite(model, data, self.J, None, 0)
        mujoco.mj_jacDot(model, data, self.J_dot, None, x, body)
        mujoco.mj_fullM(model, data, self.B)
        dq = data.qvel
        dx = self.J @ dq
        y = ddx_d + self.Kd @ (dx_d - dx) + self.Kp @ (x_d - x) - self.J_dot @ dq
        return self.B @ np.linalg.solve(self.J, y) + data.qfrc_bias


def simulate(
    law: Callable[[float, Any, Any], np.ndarray],
    q0: np.ndarray,
    *,
    duration: float,
    dt: float,
    torque_limit: float,
    disable_limits: bool = False,
    path: Path = MJCF,
) -> Log:
    """Run ``law`` on the PPP (or the model at ``path``) from (q0, 0): compile the MJCF, then
    the step1/law/step2 loop."""
    if hasattr(law, "reset"):
        law.reset()
    model = load_model(disable_limits, path)
    model.opt.timestep = dt
    data = mujoco.MjData(model)
    data.qpos[:] = q0
    steps = round(duration / dt)
    rows = steps + 1
    q_log = np.empty((rows, model.nv))
    dq_log = np.empty((rows, model.nv))
    tau_log = np.empty((rows, model.nv))
    limit = np.full(model.nv, float(torque_limit))
    for k in range(rows):
        mujoco.mj_step1(model, data)
        tau = np.minimum(np.maximum(law(k * dt, model, data), -limit), limit)
        q_log[k], dq_log[k], tau_log[k] = data.qpos, data.qvel, tau
        if k == steps:
            break
        data.qfrc_applied[:] = tau
        mujoco.mj_step2(model, data)
    return Log(q=q_log, dq=dq_log, tau=tau_log)


@dataclass(frozen=True)
class Reference:
    """A MuJoCo run of one law: its label, how to run it, its steps."""

    label: str
    run: Callable[[], Log]
    steps: int


def _run(
    law: Any, q0: np.ndarray, config: Any, disable_limits: bool = False, path: Path = MJCF
) -> Callable[[], Log]:
    def run() -> Log:
        return simulate(
            law,
            q0,
            duration=config.duration,
            dt=config.dt,
            torque_limit=config.torque_limit,
            disable_limits=disable_limits,
            path=path,
        )

    return run


def for_experiment(name: str, config: Any) -> Reference | None:
    """The MuJoCo reference of experiment ``name`` run with ``config``, or None if none exists.

    Joint-space experiments of sections 6-8 have one (same law, gains, reference, q0,
    duration, step, saturation); joint_limits="record" runs disable MuJoCo's limits.
    """
    steps = round(config.duration / config.dt)
    integrator = getattr(config, "integrator", "euler")
    if integrator != "euler":
        return None
    if name in ("joint_pd_gravity", "joint_pd_no_gravity"):
        law = JointPDLaw(config.Kp, config.Kd, Constant(config.q_d), config.gravity_compensation)
        return Reference(f"mujoco[{name}]", _run(law, np.zeros(3), config), steps)
    if name == "joint_pd_sine":
        reference = Sinusoid(amplitude=config.amplitude, omega=config.omega)
        law = JointPDLaw(config.Kp, config.Kd, reference, config.gravity_compensation)
        return Reference(f"mujoco[{name}]", _run(law, np.zeros(3), config), steps)
    if name in ("joint_inverse_dynamics", "joint_inverse_dynamics_mismatch"):
        reference = CubicSpline.per_axis(
            config.times, config.qk1, config.qk2, config.qk3, velocities=config.velocities
        )
        law = JointInverseDynamicsLaw(config.Kp, config.Kd, reference, config.mass_scale)
        q0 = reference(config.times[0])[0]
        record = config.joint_limits == "record"
        return Reference(f"mujoco[{name}]", _run(law, q0, config, record), steps)
    if name in ("adaptive_1dof", "adaptive_ppp"):
        args, _ = captured_simulation(name)
        controller, q0 = args[1], np.asarray(args[2], dtype=float)
        path = LINK_MJCF if name == "adaptive_1dof" else MJCF
        record = config.joint_limits == "record"
        law = AdaptiveLaw(controller, args[0])
        return Reference(f"mujoco[{name}]", _run(law, q0, config, record, path), steps)
    return None


@dataclass(frozen=True)
class OperationalSetup:
    """The benchmark's own operational set-up (ppp-pin's operational experiments may differ).

    OS PD: from q0 = 0 to x_d = FK(0.1, 0.1, 0.15), Kp = 400 N/m, Kd = 80 N s/m.
    OS inverse dynamics: a cubic spline in x through FK of q = 0, (0.1, 0.05, −0.1),
    (0.15, 0.1, −0.15) at t = 0, 1, 2 s, Kp = 100 s⁻², Kd = 20 s⁻¹. 3 s, 1 ms, ±50 N.
    """

    duration: float = 3.0
    dt: float = 1e-3
    torque_limit: float = 50.0


def _ee_position(q: np.ndarray) -> np.ndarray:
    model = load_model()
    data = mujoco.MjData(model)
    data.qpos[:] = q
    mujoco.mj_kinematics(model, data)
    return data.site_xpos[0].copy()


def operational_references() -> list[Reference]:
    """MuJoCo runs of an operational PD (§9) and inverse dynamics (§10) law, informational."""
    setup = OperationalSetup()
    steps = round(setup.duration / setup.dt)
    goal = Constant(tuple(_ee_position(np.array([0.1, 0.1, 0.15]))))
    points = [_ee_position(np.array(q)) for q in ((0, 0, 0), (0.1, 0.05, -0.1), (0.15, 0.1, -0.15))]
    spline = CubicSpline(times=(0.0, 1.0, 2.0), waypoints=tuple(map(tuple, points)))
    pd = OperationalPDLaw(400.0, 80.0, goal)
    inverse = OperationalInverseDynamicsLaw(100.0, 20.0, spline)
    return [
        Reference("mujoco[os_pd_gravity]", _run(pd, np.zeros(3), setup), steps),
        Reference("mujoco[os_inverse_dynamics]", _run(inverse, np.zeros(3), setup), steps),
    ]


def model_check(robot: Any, samples: int = 5, seed: int = 0) -> dict[str, float]:
    """Largest differences of B, the bias force and x between MuJoCo and Pinocchio.

    At ``samples`` seeded random states inside the limits (random q̇ too: the bias must
    still equal g, since C = 0 on the PPP).
    """
    import pinocchio as pin

    model = load_model()
    data = mujoco.MjData(model)
    rng = np.random.default_rng(seed)
    B = np.zeros((model.nv, model.nv))
    worst = {"B": 0.0, "bias_vs_g": 0.0, "x": 0.0}
    for _ in range(samples):
        q = rng.uniform(robot.q_lower, robot.q_upper)
        data.qpos[:] = q
        data.qvel[:] = rng.normal(size=model.nv)
        mujoco.mj_forward(model, data)
        mujoco.mj_fullM(model, data, B)
        B_pin = pin.crba(robot.model, robot.data, q)
        B_pin = np.triu(B_pin) + np.triu(B_pin, 1).T
        g_pin = pin.computeGeneralizedGravity(robot.model, robot.data, q)
        pin.forwardKinematics(robot.model, robot.data, q)
        x_pin = pin.updateFramePlacement(robot.model, robot.data, robot.ee_frame_id).translation
        worst["B"] = max(worst["B"], float(np.abs(B - B_pin).max()))
        worst["bias_vs_g"] = max(worst["bias_vs_g"], float(np.abs(data.qfrc_bias - g_pin).max()))
        worst["x"] = max(worst["x"], float(np.abs(data.site_xpos[0] - x_pin).max()))
    return worst
