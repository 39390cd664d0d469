"""Report sections 6-7: joint-space PD with gravity compensation and inverse dynamics."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from functools import partial
from typing import TYPE_CHECKING, Any, ClassVar

import numpy as np
import pinocchio as pin

from ppp_pin.control.joint import JointInverseDynamics, JointPD, JointTracking
from ppp_pin.experiments.common import family_result
from ppp_pin.experiments.configuration import (
    ACCELERATION_GAINS,
    JOINT_DAMPING,
    JOINT_POSITION,
    JOINT_STIFFNESS,
    SINE_UNITS,
    VELOCITY_UNITS,
    ExperimentSpec,
    RunConfig,
    check_choice,
    check_gains,
    check_matrix,
    check_scalar,
    check_times,
    check_vector,
    check_waypoints,
    final_set_point,
    is_derived,
    robot_of,
    start_of,
)
from ppp_pin.experiments.derived import OMEGA, ZETA, Derivation, vector
from ppp_pin.experiments.result import ExperimentResult, saturation_notes
from ppp_pin.robot import Robot
from ppp_pin.sim import SimulationResult, simulate
from ppp_pin.trajectory import VELOCITY_RULES, Constant, CubicSpline, Sinusoid, Trajectory

if TYPE_CHECKING:
    from ppp_pin.theory.loop import ClosedLoop

__all__ = [
    "EXPERIMENTS",
    "JointInverseDynamicsConfig",
    "JointPDConfig",
    "JointPDSineConfig",
    "check_gains",
    "scaled_masses",
]

#: The joint PD's gains and switch (§6, on a set point and on a sine).
PD_UNITS = {
    "Kp": (JOINT_STIFFNESS, "proportional gain K_P"),
    "Kd": (JOINT_DAMPING, "derivative gain K_D"),
    "gravity_compensation": ("-", "true: the law adds g(q)"),
}

@dataclass(frozen=True)
class JointPDConfig(RunConfig):
    """§6: from q0 = 0 to the set point q_d = (0.1, 0.1, 0.15) m (report figures 4, 5).

    Gains: Kp = 400 N/m and Kd = 80 N s/m on every joint. With B = diag(7.76, 4.88, 2.0) kg
    the closed loop of joint i, b_i q̈ + Kd q̇ + Kp q = Kp q_d, has ω_n = √(Kp/b_i) =
    7.2-14.1 rad/s and damping ζ = Kd / (2 √(Kp b_i)) = 0.72-1.41: no overshoot to speak of,
    settled within 1.5 s. The initial demand saturates at 50 N (recorded in the result, joint by
    joint): on d3, Kp · 0.15 = 60 N, in both experiments; with gravity compensation also on d2,
    g₂ + Kp · 0.1 = 47.87 + 40 = 87.9 N, clipped on about 16 % of the samples (without it d2
    is asked for 40 N only and does not saturate).
    """

    UNITS: ClassVar[dict[str, tuple[str, str]]] = {
        "q_d": (JOINT_POSITION, "joint set point ({joints})"),
        **PD_UNITS,
    }

    duration: float = 3.0
    q_d: tuple[float, ...] = (0.1, 0.1, 0.15)
    Kp: float = 400.0
    Kd: float = 80.0
    gravity_compensation: bool = True

    def __post_init__(self) -> None:
        super().__post_init__()
        check_vector(self, "q_d", self.nv)
        check_gains(self, "Kp", "Kd", size=self.nv)
        check_choice(self, "gravity_compensation", (True, False))

    def reference(self) -> Trajectory:
        """q_d(t): the set point."""
        return Constant(self.q_d)

    def law(self, robot: Robot) -> JointPD:
        """The law this configuration sets on ``robot``: §6's PD with its gains."""
        return JointPD(
            model=robot,
            Kp=self.Kp,
            Kd=self.Kd,
            gravity_compensation=self.gravity_compensation,
        )

    def for_robot(
        self, robot: Robot, joint: Derivation, setup: dict[str, Any]
    ) -> tuple[None, dict[str, Any]]:
        """§6 on another robot: from q_s to q_d = q_s + Δ with the rule's joint gains
        (:mod:`ppp_pin.experiments.derived`), with or without gravity compensation as here."""
        return None, {
            "q_d": vector(joint.q_target),
            "Kp": vector(joint.Kp),
            "Kd": vector(joint.Kd),
            "gravity_compensation": self.gravity_compensation,
        }

    def run(self, spec: ExperimentSpec, robot: Robot | None = None) -> ExperimentResult:
        return _run_pd(spec, self, robot)

    def loop(self, plant: Robot | None = None) -> ClosedLoop:
        """The run's closed loop for the analysis (:meth:`RunConfig.loop`): the PD at q_d."""
        from ppp_pin.theory.loop import ClosedLoop

        robot = robot_of(self, plant)
        q0 = np.asarray(start_of(self, robot), float)
        return ClosedLoop(robot, self.law(robot), np.asarray(self.q_d, float), q0)

@dataclass(frozen=True)
class JointPDSineConfig(RunConfig):
    """§6, figure 6: the PD law with gravity compensation tracking q_d = A sin(ω t).

    The report's q_d = sin(ωt) would be an amplitude of 1 m, five times the joints' ranges
    (d1, d3 ∈ [−0.2, 0.2] m, d2 ∈ [−0.2502, 0.1498] m); we run A = 0.1 m on every joint, inside
    every range (d2's upper limit is 0.1498 m), overridable. ω = 1 rad/s (the report gives
    none), chosen for the torque: gravity takes 47.87 N of d2's 50 N, which leaves d2 at most
    2.1 N / 4.88 kg = 0.44 m/s² upwards, and the start from rest against q̇_d(0) = A ω needs
    more than the steady A ω²; at ω = 1 rad/s the peak is 49.6 N (ω = 1.5 already saturates).

    Gains: those of :class:`JointPDConfig` (Kp = 400 N/m, Kd = 80 N s/m). With gravity
    compensated the PPP's closed loop is exactly linear, b_i q̈ + Kd q̇ + Kp q = Kp q_d, so the
    steady response is q_d filtered by H_i(jω) = Kp / (Kp − b_i ω² + j Kd ω): at ω = 1 rad/s a
    lag of 0.20 rad and an amplitude ratio 0.986-0.999, a tracking error of about 0.02 m (a PD
    law without feedforward cannot track a moving reference exactly). The transient (slowest
    pole −5.2 s⁻¹) dies within 1 s; the default 8 s hold more than one steady period.
    """

    UNITS: ClassVar[dict[str, tuple[str, str]]] = {
        **SINE_UNITS,
        **PD_UNITS,
    }

    duration: float = 8.0
    amplitude: tuple[float, ...] = (0.1, 0.1, 0.1)
    omega: float = 1.0
    offset: tuple[float, ...] | None = None
    Kp: float = 400.0
    Kd: float = 80.0
    gravity_compensation: bool = True

    def __post_init__(self) -> None:
        super().__post_init__()
        check_vector(self, "amplitude", self.nv)
        check_vector(self, "offset", self.nv, optional=True)
        check_scalar(self, "omega", minimum=0.0)
        check_gains(self, "Kp", "Kd", size=self.nv)
        check_choice(self, "gravity_compensation", (True, False))

    def reference(self) -> Trajectory:
        """q_d(t) = offset + A sin(ω t) (``offset`` None: 0)."""
        if self.offset is None:
            return Sinusoid(amplitude=self.amplitude, omega=self.omega)
        return Sinusoid(amplitude=self.amplitude, omega=self.omega, offset=self.offset)

    law = JointPDConfig.law  # the same §6 PD, with this configuration's gains

    def for_robot(
        self, robot: Robot, joint: Derivation, setup: dict[str, Any]
    ) -> tuple[None, dict[str, Any]]:
        """§6's sinusoid on another robot: q_s + Δ/2 + (Δ/2) sin(ω_r t), ω_r = ω/5, two
        periods, the rule's joint gains (:mod:`ppp_pin.experiments.derived`)."""
        half = 0.5 * joint.delta
        omega_r = OMEGA / 5.0
        return None, {
            "amplitude": vector(half),
            "offset": vector(joint.q_start + half),
            "omega": omega_r,
            "Kp": vector(joint.Kp),
            "Kd": vector(joint.Kd),
            "duration": round(2 * 2 * np.pi / omega_r, 3),
            "gravity_compensation": self.gravity_compensation,
        }

    def run(self, spec: ExperimentSpec, robot: Robot | None = None) -> ExperimentResult:
        notes: tuple[str, ...] = ()
        if not self.robot:
            notes = (
                "report §6 writes q_d = sin(wt), an amplitude of 1 m beyond every joint's "
                f"range; run with amplitude {list(self.amplitude)} m and omega = "
                f"{self.omega:.4g} rad/s (within the limits)",
            )
        return _run_pd(spec, self, robot, notes)

    def loop(self, plant: Robot | None = None) -> ClosedLoop:
        """The run's closed loop for the analysis (:meth:`RunConfig.loop`): the PD at the sinusoid's
        centre, its frequency ω kept for the steady response."""
        from ppp_pin.theory.loop import ClosedLoop

        robot = robot_of(self, plant)
        q_d = np.asarray(self.reference().offset, float)
        moving = (
            "time-varying reference q_d = offset + A sin(wt): the loop is analysed at its "
            f"centre q_d = {np.round(q_d, 6).tolist()}; its steady response is q_d filtered "
            "by the loop's transfer function"
        )
        q0 = np.asarray(start_of(self, robot), float)
        return ClosedLoop(
            robot, self.law(robot), q_d, q0, time_varying=moving, frequency=self.omega
        )

@dataclass(frozen=True)
class JointInverseDynamicsConfig(RunConfig):
    """§7, figures 9-10: inverse dynamics on cubic splines through the report's waypoints.

    Reference: per joint a cubic spline through qk1 = [0, 0.1, 0.2], qk2 = [0, 0.1, 0.2],
    qk3 = [0, −0.1, −0.2] m at ``times`` = 0, 1, 2 s (the report gives no times), zero initial
    and final velocities, intermediate velocities for continuous accelerations
    (:mod:`ppp_pin.trajectory`); the peak desired acceleration is 0.3 m/s².

    Joint limits: the report's waypoints take d2 to 0.2 m, beyond its upper limit 0.1498 m,
    and d3 to −0.2 m, exactly its lower limit. The report's Simulink model had no end stops,
    so by default the report's set-up is reproduced with ``joint_limits="record"``: the robot
    goes where the report's did and the excursion is recorded in ``limit_events`` and in the
    notes. ``joint_limits="stop"`` runs the same against rigid end stops (d2 then halts at
    0.1498 m), ``"error"`` refuses; override ``qk2`` (e.g. ``[0, 0.05, 0.1]``) for a
    reference inside the limits.

    Gains: Kp = 100 s⁻², Kd = 20 s⁻¹ on every joint. With the true model the error obeys
    ë + Kd ė + Kp e = 0: ω_n = 10 rad/s, ζ = 1 (critically damped, settles in about 0.6 s).
    Peak torque ≈ 49.3 N on d2 (gravity 47.87 N + 4.88 kg × 0.3 m/s²), under the 50 N limit.

    Model mismatch (figure 10): ``mass_scale`` multiplies every link's mass and rotational
    inertia in the law's model (default 1, the true model; 0.8 for the mismatch experiment: a
    scale above 1 would ask d2 for more than 50 N of gravity compensation and saturate). At
    rest the under-compensated gravity leaves d2 short by
    e₂ = (g₂ − ĝ₂) / (b̂₂₂ Kp₂) = 0.2 × 47.87 / (0.8 × 4.88 × 100) ≈ 0.0245 m; d1 and d3, which
    gravity does not load, only err while accelerating. While d2 first sags (0.15-0.5 s) the
    law asks for up to 51.7 N and is saturated at 50 N (recorded in the result).
    """

    UNITS: ClassVar[dict[str, tuple[str, str]]] = {
        "times": ("s", "instants of the waypoints, strictly increasing"),
        "qk1": ("m", "waypoints of joint d1 at `times`"),
        "qk2": ("m", "waypoints of joint d2 at `times`"),
        "qk3": ("m", "waypoints of joint d3 at `times`"),
        "waypoints": (
            JOINT_POSITION,
            "joint waypoints of a derived set-up, one row of every joint per time (null: qk1, "
            "qk2, qk3)",
        ),
        **VELOCITY_UNITS,
        **ACCELERATION_GAINS,
        "mass_scale": (
            "-",
            "factor on every link's mass and inertia in the law's model (1: exact)",
        ),
    }

    duration: float = 3.0
    joint_limits: str = "record"
    times: tuple[float, ...] = (0.0, 1.0, 2.0)
    qk1: tuple[float, ...] = (0.0, 0.1, 0.2)
    qk2: tuple[float, ...] = (0.0, 0.1, 0.2)
    qk3: tuple[float, ...] = (0.0, -0.1, -0.2)
    waypoints: tuple[tuple[float, ...], ...] | None = None
    velocities: str = "continuous"
    Kp: float = 100.0
    Kd: float = 20.0
    mass_scale: float = 1.0

    def __post_init__(self) -> None:
        super().__post_init__()
        self._check_reference()
        check_choice(self, "velocities", VELOCITY_RULES)
        check_gains(self, "Kp", "Kd", size=self.nv)
        check_scalar(self, "mass_scale", minimum=0.0, strict=True)

    def _check_reference(self) -> None:
        """The report's per-joint way points ``qk1``.. or, on a derived set-up, ``waypoints``
        (one row of nv joint values per time; the run starts on the first)."""
        if self.waypoints is None:
            check_waypoints(self, "qk1", "qk2", "qk3")
            return
        check_times(self)
        check_matrix(self, "waypoints", len(self.times), self.nv)
        object.__setattr__(self, "q_start", tuple(self.waypoints[0]))  # the run starts there

    def field_help(self) -> dict[str, tuple[str, str]]:
        """On a derived set-up ``qk1``.. are not the PPP's joints: ``waypoints`` holds them."""
        help = super().field_help()
        if self.waypoints is not None:
            unused = ("-", "unused on a derived set-up (`waypoints` holds every joint's)")
            help.update(dict.fromkeys(("qk1", "qk2", "qk3"), unused))
        return help

    def refused_overrides(self) -> dict[str, str]:
        """On a derived set-up the report's per-joint way points (``qk1``..) and ``q_start``
        (the run starts on the first way point, ``q_start`` is recomputed from it) are not
        the set-up's; on the report's, ``waypoints`` is not."""
        refused = super().refused_overrides()
        if self.waypoints is None:
            return {**refused, "waypoints": "the report's way points are qk1, qk2, qk3"}
        rows = "waypoints (one row of nv joint values per time; its first row is the start)"
        return {
            **refused,
            **{key: f"the way points on a derived set-up are {rows}" for key in
               ("qk1", "qk2", "qk3")},
            "q_start": f"the run starts on its first way point: set {rows}",
        }

    def reference(self) -> Trajectory:
        """q_d(t): the cubic splines through the way points."""
        if self.waypoints is not None:
            return CubicSpline(
                times=self.times, waypoints=self.waypoints, velocities=self.velocities
            )
        return CubicSpline.per_axis(
            self.times, self.qk1, self.qk2, self.qk3, velocities=self.velocities
        )

    def law(self, robot: Robot) -> JointInverseDynamics:
        """§7's law on ``robot``, its model's masses and inertias times ``mass_scale``."""
        model = robot if self.mass_scale == 1.0 else scaled_masses(robot, self.mass_scale)
        return JointInverseDynamics(model=model, Kp=self.Kp, Kd=self.Kd)

    def for_robot(
        self, robot: Robot, joint: Derivation, setup: dict[str, Any]
    ) -> tuple[None, dict[str, Any]]:
        """§7 on another robot: a spline through q_s, q_s + Δ/2, q_d at 0, 1, 2 s, K_p = ω²,
        K_d = 2 ζ ω (:mod:`ppp_pin.experiments.derived`), the model's mass scale as here."""
        half = 0.5 * joint.delta
        points = (joint.q_start, joint.q_start + half, joint.q_target)
        return None, {
            "waypoints": tuple(vector(p) for p in points),
            "qk1": (),
            "qk2": (),
            "qk3": (),
            "Kp": OMEGA**2,
            "Kd": 2 * ZETA * OMEGA,
            "mass_scale": self.mass_scale,
        }

    def run(self, spec: ExperimentSpec, robot: Robot | None = None) -> ExperimentResult:
        return _run_inverse_dynamics(spec, self, robot)

    def loop(self, plant: Robot | None = None) -> ClosedLoop:
        """The run's closed loop for the analysis (:meth:`RunConfig.loop`): at the spline's end."""
        from ppp_pin.theory.loop import ClosedLoop

        robot = robot_of(self, plant)
        reference = self.reference()
        q_d, moving = final_set_point(reference, self.duration)
        return ClosedLoop(
            robot,
            self.law(robot),
            q_d,
            np.asarray(reference(self.times[0])[0], float),
            time_varying=moving,
            notes=["error dynamics (exact model): e'' + Kd e' + Kp e = 0, e = q_d - q"],
        )

def scaled_masses(robot: Robot, scale: float) -> Robot:
    """A copy of ``robot`` whose link masses and rotational inertias are ``scale`` times its own.

    Centres of mass are kept. The copy has its own ``pin.Model`` and ``pin.Data``; ``robot``
    is not modified.
    """
    model = pin.Model(robot.model)
    for i in range(1, model.njoints):
        inertia = model.inertias[i]
        model.inertias[i] = pin.Inertia(
            scale * inertia.mass, inertia.lever.copy(), scale * inertia.inertia
        )
    return dataclasses.replace(robot, model=model, data=model.createData())


def _tracking_metrics(sim: SimulationResult) -> dict[str, Any]:
    error = sim.signals["q_d"] - sim.q
    return {
        "final_error": error[-1],
        "final_error_norm": float(np.linalg.norm(error[-1])),
        "rms_tracking_error": np.sqrt(np.mean(error**2, axis=0)),
        "max_abs_tracking_error": np.max(np.abs(error), axis=0),
        "peak_abs_tau": np.max(np.abs(sim.tau), axis=0),
    }


def _limit_notes(sim: SimulationResult) -> tuple[str, ...]:
    return tuple(
        f"joint {event.joint} went beyond its {event.side} limit {event.limit:.4g} m from "
        f"t = {event.first_time:.3f} s (worst {event.worst_value:.4g} m) under "
        f"joint_limits={sim.settings.joint_limits!r}"
        for event in sim.limit_events
    )


def _run_pd(
    spec: ExperimentSpec,
    config: JointPDConfig | JointPDSineConfig,
    robot: Robot | None = None,
    notes: tuple[str, ...] = (),
) -> ExperimentResult:
    robot = robot_of(config, robot)
    law = config.law(robot)
    reference = config.reference()
    controller = JointTracking(law=law, reference=reference)
    sim = simulate(robot, controller, start_of(config, robot), settings=config)
    notes = (*notes, *saturation_notes(sim), *_limit_notes(sim))
    return family_result(spec, config, robot, sim, law.gains(), _tracking_metrics(sim), notes)


def _run_inverse_dynamics(
    spec: ExperimentSpec, config: JointInverseDynamicsConfig, robot: Robot | None = None
) -> ExperimentResult:
    robot = robot_of(config, robot)
    law = config.law(robot)
    reference = config.reference()
    controller = JointTracking(law=law, reference=reference)
    sim = simulate(robot, controller, reference(config.times[0])[0], settings=config)
    metrics = _tracking_metrics(sim)
    mismatch = None
    if config.mass_scale != 1.0:
        masses = [robot.model.inertias[i].mass for i in range(1, robot.model.njoints)]
        mismatch = {
            "mass_scale": config.mass_scale,
            "what": "link masses and rotational inertias of the law's model times mass_scale",
            "plant_masses": masses,
            "model_masses": [config.mass_scale * m for m in masses],
        }
    notes: tuple[str, ...] = (
        f"waypoints qk1 = {list(config.qk1)}, qk2 = {list(config.qk2)}, qk3 = {list(config.qk3)} "
        f"m at t = {list(config.times)} s (the report's: [0, 0.1, 0.2], [0, 0.1, 0.2], "
        "[0, -0.1, -0.2]); d2's range is [-0.2502, 0.1498] m, d3's [-0.2, 0.2] m",
    )
    if is_derived(config):
        notes = ()
    notes = (*notes, *saturation_notes(sim), *_limit_notes(sim))
    return family_result(
        spec, config, robot, sim, law.gains(), metrics, notes, model_mismatch=mismatch
    )


EXPERIMENTS = (
    ExperimentSpec(
        "joint_pd_gravity", 6, (4,), "Joint-space PD with gravity compensation",
        JointPDConfig, claims=("rest",),
    ),
    ExperimentSpec(
        "joint_pd_no_gravity", 6, (5,), "Joint-space PD without gravity compensation",
        partial(JointPDConfig, gravity_compensation=False), claims=("rest",),
    ),
    ExperimentSpec(
        "joint_pd_sine", 6, (6,),
        "Joint-space PD with gravity compensation, sinusoidal reference",
        JointPDSineConfig, claims=("periodic",),
    ),
    ExperimentSpec(
        "joint_inverse_dynamics", 7, (9,), "Joint-space inverse dynamics, cubic-spline reference",
        JointInverseDynamicsConfig, claims=("tracking",),
    ),
    ExperimentSpec(
        "joint_inverse_dynamics_mismatch", 7, (10,),
        "Joint-space inverse dynamics with a mismatched model",
        partial(JointInverseDynamicsConfig, mass_scale=0.8),
        claims=("mismatch",),
    ),
)
