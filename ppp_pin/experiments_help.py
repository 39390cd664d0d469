"""What each settable key of an experiment means: unit and meaning, for ``ppp-pin show``.

:func:`describe` lists every field of ``experiments.config(name)`` (the keys ``--set`` and the
keyword overrides of :func:`ppp_pin.experiments.run` accept) with its default, its unit and
its meaning. Units follow the report's notation; where a key's unit depends on the law (a
gain K_P is a stiffness [N/m] in a PD law but a squared frequency [1/s²] in an inverse-dynamics
law, which multiplies it by the model's inertia), :data:`BY_CONFIG` gives it per configuration
class.
"""

from __future__ import annotations

import dataclasses
import json
from dataclasses import dataclass
from typing import Any

from ppp_pin.errors import ExperimentError
from ppp_pin.jsonable import jsonable

__all__ = ["BY_CONFIG", "FIELDS", "FieldHelp", "describe", "render"]

#: A joint quantity's unit, resolved per joint from the robot's joint types (m or rad) by
#: :func:`ppp_pin.robot.joint_quantity_units`; "{joints}" in a meaning reads the joint names.
_POSITION, _EFFORT, _STIFFNESS, _DAMPING = (
    "joint position", "joint effort", "joint stiffness", "joint damping"
)

#: field name -> (unit, meaning), for every field of every experiment's configuration.
FIELDS: dict[str, tuple[str, str]] = {
    # the fields every set-up derived for another robot adds (experiments._base.OnRobot)
    "robot": ("-", "the robot the set-up was derived for (a built-in name, URDF or card path)"),
    "ee": ("-", "its end-effector frame (null: the robot's default)"),
    "q_start": (_POSITION, "start configuration q_s of the derived set-up, one value per joint "
                "({joints})"),
    "setup": ("-", "the numbers of the derivation rule, as written to NAME.json"),
    "duration": ("s", "simulated time"),
    "dt": ("s", "fixed step of the simulation and of the digital controller"),
    "integrator": ("-", '"euler" (semi-implicit Euler) or "rk4"'),
    "joint_limits": (
        "-",
        '"stop" (rigid end stops), "record" (run through, record the excursion) or "error"',
    ),
    "torque_limit": (_EFFORT, "saturation of every joint; null: each joint's URDF effort"),
    "q_d": (_POSITION, "joint set point ({joints})"),
    "Kp": ("N/m", "proportional gain K_P"),
    "Kd": ("N s/m", "derivative gain K_D"),
    "gravity_compensation": ("-", "true: the law adds g(q)"),
    "amplitude": (_POSITION, "amplitude A of the reference q_d = A sin(ω t), per joint ({joints})"),
    "omega": ("rad/s", "angular frequency ω of the sinusoidal reference"),
    "times": ("s", "instants of the waypoints, strictly increasing"),
    "qk1": ("m", "waypoints of joint d1 at `times`"),
    "qk2": ("m", "waypoints of joint d2 at `times`"),
    "qk3": ("m", "waypoints of joint d3 at `times`"),
    "velocities": (
        "-",
        'spline velocities at the via points: "continuous" (continuous accelerations) or '
        '"heuristic" (zero where the slope changes sign)',
    ),
    "mass_scale": ("-", "factor on every link's mass and inertia in the law's model (1: exact)"),
    "offset": (_POSITION, "mean of the reference q_d = offset + A sin(ω t) ({joints})"),
    "Lambda": ("1/s", "Λ of the sliding surface σ = ė + Λ e"),
    "KD": (_DAMPING, "gain K_D on the sliding variable σ ({joints})"),
    "Gamma": ("θ²/(N m s)", "adaptation gains Γ = diag(γ1, γ2, γ3)"),
    "theta0_fraction": ("-", "initial estimates θ̂(0) = fraction × true θ"),
    "columns": ("-", "columns of Pinocchio's joint-torque regressor that are estimated"),
    "x_0": ("m", "initial end-effector position"),
    "x_d": ("m", "desired end-effector position"),
    "x_waypoints": ("m", "waypoints of x_d,x at `times`"),
    "y_waypoints": ("m", "waypoints of x_d,y at `times`"),
    "z_waypoints": ("m", "waypoints of x_d,z at `times`"),
    "stiffness": ("N/m", "stiffness K of the elastic contact plane"),
    "normal": ("-", "unit normal n of the plane, pointing into it"),
    "rest_position": ("m", "a point x_r of the undeformed plane"),
    "Md": ("kg", "desired inertia M_d"),
    "Mt": ("kg", "inertia M_t of the compliant frame Σ_t"),
    "Kdt": ("N s/m", "damping K_Dt of the compliant frame"),
    "Kpt": ("N/m", "stiffness K_Pt of the compliant frame"),
    "f_d": ("N", "desired contact force f_d"),
    "Kf": ("m/N", "proportional force gain K_F of C_F = K_F + K_I/s"),
    "Ki": ("m/(N s)", "integral force gain K_I of C_F"),
    "x_I0": ("m", "initial state x_I(0) of the force integrator; null: bumpless start"),
    "x_d_ramp": ("s", "duration of the rest-to-rest cubic from x_0 to x_d (0: a step)"),
    "arm": ("-", '"ur5" or "panda"'),
    "q0": (_POSITION, "start configuration, one value per joint ({joints})"),
    "singular_threshold": ("-", "μ_0: below μ_min = λ_min(J_A B⁻¹ J_Aᵀ) the inverse is damped"),
    "min_sin_theta": ("-", "smallest |sin θ| of the ZYZ angles a pose reference may reach"),
    "waypoints": ("m, rad", "pose waypoints (x, y, z [m], φ, θ, ψ [rad]) at `times`"),
    "q_posture": (_POSITION, "null-space posture ({joints}); null: no posture term"),
    "K_null": (_STIFFNESS, "stiffness of the null-space posture term"),
    "D_null": (_DAMPING, "damping of the null-space posture term"),
}

_ACCELERATION = {
    "Kp": ("1/s²", "proportional gain K_P (the law multiplies it by the model's inertia)"),
    "Kd": ("1/s", "derivative gain K_D (the law multiplies it by the model's inertia)"),
}
_JOINT_PD = {
    "Kp": (_STIFFNESS, "proportional gain K_P"),
    "Kd": (_DAMPING, "derivative gain K_D"),
}
_INNER_LOOP = {
    "Kp": ("N/m", "stiffness K_P of the inner position loop (with M_d)"),
    "Kd": ("N s/m", "damping K_D of the inner position loop (with M_d)"),
}

#: Configuration class name -> {field: (unit, meaning)} where it differs from :data:`FIELDS`.
BY_CONFIG: dict[str, dict[str, tuple[str, str]]] = {
    "JointInverseDynamicsConfig": _ACCELERATION,
    "JointInverseDynamicsOnRobot": {
        **{f"qk{i}": ("-", "unused on a derived set-up (`waypoints` holds every joint's)")
           for i in (1, 2, 3)},
        **_ACCELERATION,
        "waypoints": (_POSITION, "joint waypoints of the derived spline, one row per time"),
    },
    "OperationalInverseDynamicsOnRobot": _ACCELERATION,
    "OperationalInverseDynamicsConfig": _ACCELERATION,
    "ArmPoseConfig": _ACCELERATION,
    "ArmJointInverseDynamicsConfig": {
        **_ACCELERATION,
        "waypoints": (_POSITION, "joint waypoints, one configuration per time after q0"),
    },
    "AdmittanceConfig": {
        "Kp": ("1/s²", "proportional gain K_P of the inner motion loop"),
        "Kd": ("1/s", "derivative gain K_D of the inner motion loop"),
    },
    "ImpedanceConfig": {
        "Kp": ("N/m", "desired stiffness K_P of the impedance"),
        "Kd": ("N s/m", "desired damping K_D of the impedance"),
    },
    "ArmImpedanceConfig": {
        "Kp": ("N/m, N m/rad", "desired stiffness K_P (positions, angles)"),
        "Kd": ("N s/m, N m s/rad", "desired damping K_D (positions, angles)"),
        "Md": ("kg, kg m²", "desired inertia M_d (positions, angles)"),
    },
    "ArmPDConfig": {
        "x_d": ("m, rad", "desired pose (x, y, z [m], ZYZ angles φ, θ, ψ [rad])"),
        "Kp": ("N/m, N m/rad", "stiffness K_P (positions, angles)"),
        "Kd": ("N s/m, N m s/rad", "damping K_D (positions, angles)"),
    },
    "ArmAdmittanceConfig": {
        "Kp": ("1/s²", "proportional gain K_P of the inner motion loop"),
        "Kd": ("1/s", "derivative gain K_D of the inner motion loop"),
        "Mt": ("kg, kg m²", "inertia M_t of the compliant frame (positions, angles)"),
        "Kdt": ("N s/m, N m s/rad", "damping K_Dt of the compliant frame (positions, angles)"),
        "Kpt": ("N/m, N m/rad", "stiffness K_Pt of the compliant frame (positions, angles)"),
    },
    "ArmParallelConfig": {
        "x_d": ("m, rad", "pose the position loop holds (null: the pose of q0)"),
    },
    "ForceControlConfig": _INNER_LOOP,
    "ParallelForcePositionConfig": _INNER_LOOP,
    "ArmForceConfig": {
        **_INNER_LOOP,
        "Md": ("kg, kg m²", "desired inertia M_d of the inner loop (positions, angles)"),
        "f_d": ("N", "desired force along the table's normal"),
    },
    "AdaptivePPPConfig": {
        "Gamma": ("kg²/(N s)", "adaptation gains Γ = diag(γ1, γ2, γ3) of the three masses"),
    },
    "Adaptive1DoFConfig": {"amplitude": (_POSITION, "amplitude A of q_d = offset + A sin(ω t)")},
    "AdaptiveOnRobot": {
        "Gamma": ("θ²/(τ s)", "adaptation gains Γ, one per estimated regressor column"),
    },
    "JointPDConfig": _JOINT_PD,
    "JointPDSineConfig": _JOINT_PD,
}


@dataclass(frozen=True)
class FieldHelp:
    """One settable key: its name, default (JSON text), unit and meaning."""

    name: str
    default: str
    unit: str
    meaning: str


def _lookup(config_class: type, name: str) -> tuple[str, str]:
    """The unit and meaning of field ``name``: the first class of ``config_class``'s MRO that
    :data:`BY_CONFIG` gives it for, else :data:`FIELDS`."""
    for base in config_class.__mro__:
        specific = BY_CONFIG.get(base.__name__, {})
        if name in specific:
            return specific[name]
    if name not in FIELDS:
        raise KeyError(
            f"{config_class.__name__}.{name} has no unit and meaning in ppp_pin.experiments_help"
        )
    return FIELDS[name]


def _json(value: Any) -> str:
    """A default as JSON text, by the package's one rule (:mod:`ppp_pin.jsonable`)."""
    return json.dumps(jsonable(value), default=repr)


def _unit(unit: str, joint_units: list[str]) -> str:
    """``unit`` itself, or for a joint quantity (:data:`_POSITION`, ...) its unit on each joint
    of the robot (one unit when they agree, else one per joint, comma-separated)."""
    from ppp_pin.robot import joint_quantity_units

    if not unit.startswith("joint "):
        return unit
    units = joint_quantity_units(joint_units, unit.removeprefix("joint "))
    return units[0] if len(set(units)) == 1 else ", ".join(units)


def describe(name: str, **robot: Any) -> list[FieldHelp]:
    """Every settable key of experiment ``name`` with its default, unit and meaning;
    ``robot=``, ``ee=`` as :func:`ppp_pin.experiments.config` (the defaults derived for it).
    A joint quantity's unit (a set point in m or rad, a gain in N/m or N m/rad) and the joint
    names come from the robot the experiment runs on (:func:`ppp_pin.experiments.robot_for`).

    Raises:
        ExperimentError: an unknown experiment (the message lists the valid names), or a
            robot its family does not fit.
    """
    from ppp_pin import experiments

    config = experiments.config(name, **robot)
    on = experiments.robot_for(name, config)
    cls = type(config)
    refused = config.refused_overrides()
    out = []
    for field in dataclasses.fields(config):
        unit, meaning = _lookup(cls, field.name)
        unit = _unit(unit, on.joint_units)
        meaning = meaning.replace("{joints}", ", ".join(on.joint_names))
        if field.name in refused:  # shown for what it is, with why it cannot be set
            meaning = f"{meaning} (not settable here: {refused[field.name]})"
        out.append(FieldHelp(field.name, _json(getattr(config, field.name)), unit, meaning))
    return out


def render(name: str, **robot: Any) -> str:
    """:func:`describe` as an aligned text table, headed by the experiment's title."""
    from ppp_pin import experiments
    from ppp_pin.plotting import LAST_REPORT_SECTION

    spec = experiments.get(name)
    rows = describe(name, **robot)
    title = experiments.title(name, robot=robot.get("robot"), ee=robot.get("ee"))
    if not rows:
        raise ExperimentError(f"experiment {name!r} has no settable keys")
    key_width = max(len(r.name) for r in rows)
    default_width = min(40, max(len(r.default) for r in rows))
    unit_width = max(len(r.unit) for r in rows)
    lines = [
        f"{name}: " + (f"§{spec.section} " if spec.section <= LAST_REPORT_SECTION else "")
        + title,
        "set with --set KEY=VALUE; values as JSON (2.0, [0, 0.1, 0.2], null, true), strings"
        " bare (integrator=rk4)",
        "",
        f"{'key':{key_width}s}  {'default':{default_width}s}  {'unit':{unit_width}s}  meaning",
    ]
    for r in rows:
        lines.append(
            f"{r.name:{key_width}s}  {r.default:{default_width}s}  {r.unit:{unit_width}s}  "
            f"{r.meaning}"
        )
    return "\n".join(lines)
