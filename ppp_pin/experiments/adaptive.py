"""Report section 8: Slotine–Li adaptive control of the 1-DoF link, and of the PPP (extra)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, ClassVar

import numpy as np

from ppp_pin import settling
from ppp_pin.control.adaptive import (
    AdaptiveTracking,
    LinkRegressor,
    PinocchioRegressor,
    SlotineLi,
)
from ppp_pin.errors import ExperimentError
from ppp_pin.experiments.common import family_result
from ppp_pin.experiments.configuration import (
    JOINT_DAMPING,
    JOINT_POSITION,
    SINE_UNITS,
    ExperimentSpec,
    RunConfig,
    check_gains,
    check_scalar,
    check_vector,
    is_derived,
    robot_of,
)
from ppp_pin.experiments.derived import Derivation, adaptive_parameters, vector
from ppp_pin.experiments.result import ExperimentResult, saturation_notes
from ppp_pin.robot import Robot, load_robot, urdf_path
from ppp_pin.sim import SimulationResult, simulate
from ppp_pin.trajectory import Sinusoid

if TYPE_CHECKING:
    from ppp_pin.theory.loop import ClosedLoop

__all__ = [
    "EXPERIMENTS",
    "Adaptive1DoFConfig",
    "AdaptivePPPConfig",
    "excitation",
]

_THETA_NOTE = (
    "initial estimates theta_hat(0) = {fraction} theta: the report's '0.8%' is read as 80% "
    "(0.8 times the truth); 0.8% would start the estimates near zero"
)


@dataclass(frozen=True)
class Adaptive1DoFConfig(RunConfig):
    """§8: the link I q̈ + F q̇ + G sin q = τ of ``urdf/link1dof.urdf`` tracking q_d = sin(ωt).

    Plant (our numbers; the report gives none): I = 0.2403 kg m², F = 0.5 N m s/rad,
    G = 5.886 N m. Reference: amplitude 1 rad as in the report, ω = 2 rad/s (not given),
    ``offset`` 0; the link starts at rest at q_d(0). Initial estimates θ̂(0) = 0.8 θ.

    Gains. Λ = 5 s⁻¹: the sliding surface σ = 0 is ė + Λ e = 0, a 0.2 s time constant.
    K_D = 10 N m s/rad: σ's own pole (F + K_D)/I = 44 s⁻¹ is far above ω and the adaptation.
    Γ = diag(2, 7.5, 35) in the units of θ² per N m rad/s s: roughly γ/E[Y_i²] for the three
    columns (E[q̈_r²] ≈ 8, E[q̇_r²] ≈ 2, E[sin² q] ≈ 0.39 at ω = 2), so the three columns adapt
    at similar rates, slow enough against σ's pole for the averaged picture to hold. Peak
    torque about 23 N m, under the 50 N m limit.

    Excitation: for a single zero-mean sinusoid q̈_r ≈ −ω² q and sin q ≈ 0.88 q are almost
    collinear (what tells them apart is sin q's third harmonic, about 4 % of its first): the
    normalised excitation matrix has a smallest eigenvalue near 1e-3, so F and the combination
    of I and G the motion excites converge within seconds but I and G separately converge
    slowly (a few per cent after 15 s). ``offset`` = 0.5 rad (q_d = 0.5 + sin ωt, still
    amplitude 1) lifts that eigenvalue to 0.18 and every estimate converges (see
    :func:`excitation` and the result's metrics).
    """

    UNITS: ClassVar[dict[str, tuple[str, str]]] = {
        "amplitude": (JOINT_POSITION, "amplitude A of q_d = offset + A sin(ω t)"),
        "omega": ("rad/s", "angular frequency ω of the sinusoidal reference"),
        "offset": (
            JOINT_POSITION, "mean of the reference q_d = offset + A sin(ω t) ({joints})"
        ),
        "Lambda": ("1/s", "Λ of the sliding surface σ = ė + Λ e"),
        "KD": (JOINT_DAMPING, "gain K_D on the sliding variable σ ({joints})"),
        "Gamma": ("θ²/(N m s)", "adaptation gains Γ = diag(γ1, γ2, γ3)"),
        "theta0_fraction": ("-", "initial estimates θ̂(0) = fraction × true θ"),
    }

    duration: float = 15.0
    amplitude: float = 1.0
    omega: float = 2.0
    offset: float = 0.0
    Lambda: float = 5.0
    KD: float = 10.0
    Gamma: tuple[float, ...] = (2.0, 7.5, 35.0)
    theta0_fraction: float = 0.8

    HOME_NV: ClassVar[int | None] = 1  # the link

    @property
    def home(self) -> str:
        """The 1-DoF link of ``urdf/link1dof.urdf``."""
        return "link1dof"

    def __post_init__(self) -> None:
        super().__post_init__()
        for key in ("amplitude", "omega", "offset", "theta0_fraction"):
            check_scalar(self, key)
        check_gains(self, "Lambda", "KD", size=1, positive=("Lambda",))
        check_gains(self, "Gamma", size=len(LinkRegressor.parameter_names))

    def reference(self) -> Sinusoid:
        """q_d(t) = offset + A sin(ω t)."""
        return Sinusoid(amplitude=(self.amplitude,), omega=self.omega, offset=self.offset)

    def law(self, robot: Robot) -> SlotineLi:
        """§8's Slotine–Li law with the link's own regressor Y = [q̈_r, q̇_r, sin q]."""
        return SlotineLi(
            regressor=LinkRegressor(), Lambda=self.Lambda, KD=self.KD, Gamma=self.Gamma
        )

    def parameters(self, robot: Robot) -> np.ndarray:
        """θ = [I, F, G] of ``robot`` (:meth:`LinkRegressor.true_parameters`)."""
        return LinkRegressor.true_parameters(robot)

    def for_robot(
        self, robot: Robot, joint: Derivation, setup: dict[str, Any]
    ) -> tuple[type[RunConfig], dict[str, Any]]:
        """On another robot the link's regressor gives way to the robot's own: the rule of
        :meth:`AdaptivePPPConfig.for_robot` (one derived set-up of §8 on any robot)."""
        return AdaptivePPPConfig().for_robot(robot, joint, setup)

    def run(self, spec: ExperimentSpec, robot: Robot | None = None) -> ExperimentResult:
        if robot is not None:
            raise ExperimentError(f"{spec.name!r} runs on its own robot only, not on a given one")
        return _run_1dof(spec, self)

    def loop(self, plant: Robot | None = None) -> ClosedLoop:
        """The run's closed loop for the analysis (:meth:`RunConfig.loop`): on the link."""
        return _loop(self, load_robot(urdf_path("link1dof")))


@dataclass(frozen=True)
class AdaptivePPPConfig(RunConfig):
    """Beyond the report: the same law on the PPP, Y from Pinocchio's joint torque regressor.

    Parameters: a PPP's joint torques, τ1 = (m1+m2+m3) q̈1, τ2 = (m2+m3)(q̈2 + g0),
    τ3 = m3 q̈3, depend on the three link masses only (no link rotates, so first moments and
    rotational inertias never enter: their 27 regressor columns vanish identically), so θ =
    (m1, m2, m3) [kg], columns 0, 10, 20 of Pinocchio's 30. Reference: q_d,i = A_i sin(ω_i t)
    with A = 0.1 m (inside every joint range) and ω = (4, 1, 5) rad/s: fast on d1 and d3 to
    excite their masses, slow on d2, whose 50 N are almost all spent on gravity. θ̂(0) = 0.8 θ.

    Gains. Λ = 10 s⁻¹; K_D = 40 N s/m (σ's pole K_D/b_i = 5-20 s⁻¹); Γ = diag(20, 0.5, 5)
    kg² per N s, roughly inverse to each column's excitation (a1² ≈ 1.3, (q̈2 + g0)² ≈ 96).

    Torque limit: 100 N, not the report's 50. With θ̂(0) = 0.8 θ the law first supplies only
    38.3 of d2's 47.87 N of gravity; d2 sags and the correction asks for up to 54 N, which a
    50 N limit clips, and the clipped adaptation then winds up and diverges. Override
    ``torque_limit=50`` to see it.

    What converges (honestly): the tracking error, m1 and the gravity-loaded sum m2 + m3
    (under 1 % after 8 s); m2 and m3 separately are told apart only by d3's acceleration
    against the gravity term and converge slowly (10-20 % after 8 s; smallest normalised
    excitation eigenvalue ≈ 0.015).
    """

    UNITS: ClassVar[dict[str, tuple[str, str]]] = {
        **SINE_UNITS,
        "Lambda": ("1/s", "Λ of the sliding surface σ = ė + Λ e"),
        "KD": (JOINT_DAMPING, "gain K_D on the sliding variable σ ({joints})"),
        "Gamma": ("kg²/(N s)", "adaptation gains Γ = diag(γ1, γ2, γ3) of the three masses"),
        "theta0_fraction": ("-", "initial estimates θ̂(0) = fraction × true θ"),
        "columns": ("-", "columns of Pinocchio's joint-torque regressor that are estimated"),
    }

    duration: float = 8.0
    amplitude: tuple[float, ...] = (0.1, 0.1, 0.1)
    omega: tuple[float, ...] = (4.0, 1.0, 5.0)
    offset: tuple[float, ...] | None = None
    Lambda: float = 10.0
    KD: float = 40.0
    Gamma: tuple[float, ...] = (20.0, 0.5, 5.0)
    torque_limit: float = 100.0
    theta0_fraction: float = 0.8
    columns: tuple[int, ...] = (0, 10, 20)

    def __post_init__(self) -> None:
        super().__post_init__()
        nv = self.nv
        check_vector(self, "amplitude", nv)
        check_vector(self, "omega", nv)
        check_vector(self, "offset", nv, optional=True)
        check_scalar(self, "theta0_fraction")
        columns = self.columns
        if (
            not isinstance(columns, (list, tuple))
            or not columns
            or not all(isinstance(c, (int, np.integer)) for c in columns)
            or any(isinstance(c, bool) for c in columns)
            or len(set(columns)) != len(columns)
            or min(columns) < 0
            or max(columns) >= 10 * nv
        ):
            raise ValueError(
                f"columns must be distinct integers in [0, {10 * nv}) (10 inertial parameters "
                f"per link, e.g. the default [0, 10, 20], the link masses), got {columns!r}"
            )
        object.__setattr__(self, "columns", tuple(int(c) for c in columns))
        check_gains(self, "Lambda", "KD", size=nv, positive=("Lambda",))
        check_gains(self, "Gamma", size=len(columns))
        if self.robot:  # a derived set-up starts on its reference
            start = np.asarray(self.reference()(0.0)[0], dtype=float)
            object.__setattr__(self, "q_start", tuple(float(x) for x in start))

    def reference(self) -> Sinusoid:
        """q_d(t) = offset + A sin(ω t), per joint (``offset`` None: 0)."""
        if self.offset is None:
            return Sinusoid(amplitude=self.amplitude, omega=self.omega)
        return Sinusoid(amplitude=self.amplitude, omega=self.omega, offset=self.offset)

    def field_help(self) -> dict[str, tuple[str, str]]:
        """On a derived set-up Γ has one gain per estimated regressor column."""
        help = super().field_help()
        if self.robot:
            help["Gamma"] = ("θ²/(τ s)", "adaptation gains Γ, one per estimated regressor column")
        return help

    def refused_overrides(self) -> dict[str, str]:
        """A derived set-up starts on its reference (``q_start`` follows ``offset``)."""
        refused = super().refused_overrides()
        if self.robot:
            refused["q_start"] = "the run starts on its reference, q_d(0) = offset: set offset"
        return refused

    def law(self, robot: Robot) -> SlotineLi:
        """The Slotine–Li law on ``robot``'s Pinocchio regressor, restricted to ``columns``."""
        regressor = PinocchioRegressor(robot=robot, columns=self.columns)
        return SlotineLi(regressor=regressor, Lambda=self.Lambda, KD=self.KD, Gamma=self.Gamma)

    def parameters(self, robot: Robot) -> np.ndarray:
        """θ the estimates are measured against: the selected inertial parameters of
        ``robot`` (the PPP's masses), or on a set-up derived for another robot the base
        parameters the kept columns stand for (``setup["adaptive"]["theta_base"]``)."""
        if is_derived(self):
            return np.asarray(self.setup["adaptive"]["theta_base"], dtype=float)
        return PinocchioRegressor.all_parameters(robot)[list(self.columns)]

    def for_robot(
        self, robot: Robot, joint: Derivation, setup: dict[str, Any]
    ) -> tuple[type[RunConfig], dict[str, Any]]:
        """§8 on another robot (:mod:`ppp_pin.experiments.derived`): Slotine–Li on its own
        regressor, the columns that matter (:func:`~ppp_pin.experiments.derived.
        adaptive_parameters`, recorded in ``setup["adaptive"]``), per joint the sinusoid
        q_s + Δ/2 + (Δ/2) sin(ω_i t), ω_i = 1, 1.5, 2, ... rad/s, Λ = 5 s⁻¹, K_D,i = 10 b_i."""
        adaptive = adaptive_parameters(robot, joint)
        setup["adaptive"] = adaptive
        half = 0.5 * joint.delta
        return AdaptivePPPConfig, {
            "amplitude": vector(half),
            "offset": vector(joint.q_start + half),
            "omega": vector(1.0 + 0.5 * np.arange(robot.nv)),
            "Lambda": 5.0,
            "KD": vector(10.0 * joint.b_max),
            "Gamma": vector(adaptive["gamma"]),
            "columns": tuple(adaptive["columns"]),
            "duration": 8.0,
        }

    def run(self, spec: ExperimentSpec, robot: Robot | None = None) -> ExperimentResult:
        return _run_ppp(spec, self, robot)

    def loop(self, plant: Robot | None = None) -> ClosedLoop:
        """The run's closed loop for the analysis (:meth:`RunConfig.loop`)."""
        return _loop(self, robot_of(self, plant))


def _loop(config: Adaptive1DoFConfig | AdaptivePPPConfig, robot: Robot) -> ClosedLoop:
    """The adaptive loop at the sinusoid's centre with the estimates frozen at the truth."""
    from ppp_pin.theory.loop import ClosedLoop

    reference = config.reference()
    moving = "time-varying reference (a sinusoid): the loop is analysed at its centre q_d = offset"
    return ClosedLoop(
        robot,
        config.law(robot),
        np.asarray(reference.offset, float),
        np.asarray(reference(0.0)[0], float),
        theta_hat=config.parameters(robot),
        time_varying=moving,
    )


def excitation(law: SlotineLi, sim: SimulationResult) -> np.ndarray:
    """Eigenvalues of the normalised excitation matrix D M D along a run, ascending.

    M = mean over the log of Yᵀ Y at (q, q̇, q̇_r, q̈_r), D = diag(M)^(-1/2): 1 for
    orthogonal, equally strong columns, 0 for a direction the motion never excites.
    """
    rows = []
    for q, dq, q_d, dq_d, ddq_d in zip(
        sim.q, sim.dq, sim.signals["q_d"], sim.signals["dq_d"], sim.signals["ddq_d"]
    ):
        dq_r = dq_d + law.Lambda.dot(q_d - q)  # the law's own dq_r, ddq_r
        ddq_r = ddq_d + law.Lambda.dot(dq_d - dq)
        rows.append(law.regressor(q, dq, dq_r, ddq_r))
    Y = np.concatenate(rows)
    M = Y.T @ Y / len(rows)
    scale = 1.0 / np.sqrt(np.maximum(np.diag(M), 1e-300))
    return np.linalg.eigvalsh(scale[:, None] * M * scale[None, :])


def _metrics(law: SlotineLi, sim: SimulationResult, theta: np.ndarray) -> dict[str, Any]:
    error = sim.signals["q_d"] - sim.q
    theta_hat = sim.signals["theta_hat"]
    tail = settling.tracking_tail(sim.t)
    return {
        "final_error": error[-1],
        "rms_tracking_error": np.sqrt(np.mean(error**2, axis=0)),
        "max_abs_error_last_2s": np.max(np.abs(error[tail]), axis=0),
        "theta": theta,
        "theta_hat_final": theta_hat[-1],
        "parameter_error_relative": np.divide(
            theta_hat[-1] - theta,
            theta,
            out=np.full(theta.shape, np.nan),
            where=np.abs(theta) > 1e-12 * np.abs(theta).max(initial=0.0),  # a zero of rounding
        ),
        "excitation_eigenvalues": excitation(law, sim),
    }


def _run(
    spec: ExperimentSpec,
    robot: Robot,
    law: SlotineLi,
    reference: Sinusoid,
    theta: np.ndarray,
    config: Adaptive1DoFConfig | AdaptivePPPConfig,
    notes: tuple[str, ...],
) -> ExperimentResult:
    controller = AdaptiveTracking(
        law=law, reference=reference, theta0=config.theta0_fraction * theta
    )
    sim = simulate(robot, controller, reference(0.0)[0], settings=config)
    notes = (*notes, _THETA_NOTE.format(fraction=config.theta0_fraction))
    notes = (*notes, *saturation_notes(sim))
    metrics = _metrics(law, sim, theta)
    return family_result(
        spec, config, robot, sim, law.gains(), metrics, notes, arrays={"theta": theta}
    )


def _run_1dof(spec: ExperimentSpec, config: Adaptive1DoFConfig) -> ExperimentResult:
    robot = load_robot(urdf_path("link1dof"))
    law = config.law(robot)
    notes = (
        "plant I ddq + F dq + G sin q = tau; regressor Y = [ddq_r, dq_r, sin q] with "
        "theta = [I, F, G]: the report's theta = [F, I, G] pairs ddq_r with F and dq_r "
        "with I, which contradicts its plant equation",
        "update law d(theta_hat)/dt = Gamma Y^T sigma (the report's diag(gamma) form), "
        "sigma = dq_r - dq, integrated by forward Euler once per sample",
    )
    return _run(spec, robot, law, config.reference(), config.parameters(robot), config, notes)


def _run_ppp(
    spec: ExperimentSpec, config: AdaptivePPPConfig, robot: Robot | None = None
) -> ExperimentResult:
    robot = robot_of(config, robot)
    law = config.law(robot)
    regressor = law.regressor
    reference = config.reference()
    theta = config.parameters(robot)
    if is_derived(config):
        notes: tuple[str, ...] = (
            "Y from pinocchio.computeJointTorqueRegressor(q, dq_r, ddq_r), columns "
            f"{list(config.columns)} ({', '.join(regressor.parameter_names)}): the columns "
            "that do not vanish over the joint box, a linearly independent subset; Y uses "
            "C(q, dq_r) dq_r for C(q, dq) dq_r and leaves the joint damping out, exact only "
            "where no link rotates",
            "theta: the base parameters the kept columns stand for (setup.adaptive.theta_base)",
        )
        return _run(spec, robot, law, reference, theta, config, notes)
    notes = (
        "Y from pinocchio.computeJointTorqueRegressor(q, dq_r, ddq_r), columns "
        f"{list(config.columns)} ({', '.join(regressor.parameter_names)}); exact for the "
        "PPP since C = 0; the other inertial parameters do not enter a PPP's dynamics",
        f"torque limit {config.torque_limit:g} N (the report's 50 N leaves d2 2.1 N above "
        "gravity, too little for the transient of the 0.8 theta start)",
    )
    return _run(spec, robot, law, reference, theta, config, notes)


EXPERIMENTS = (
    ExperimentSpec(
        "adaptive_1dof", 8, (), "Slotine-Li adaptive control of a 1-DoF link under gravity",
        Adaptive1DoFConfig, claims=("follows",),
    ),
    ExperimentSpec(
        "adaptive_ppp", 8, (), "Slotine-Li adaptive control of the PPP (beyond the report)",
        AdaptivePPPConfig, claims=("settles",),
    ),
)
