"""Robot cards: a serial robot written from its DH table, and the URDF it stands for.

A card is a small TOML file a student writes from the DH table of their robot: one
``[[joints]]`` entry per row (standard DH, A_i = Rz(θ_i) Tz(d_i) Tx(a_i) Rx(α_i); the joint
variable adds to θ for a revolute joint, to d for a prismatic one), with its limits, effort
and damping and the link it moves: a solid (box, cylinder, hollow cylinder, sphere) with
its mass or density, or a mass with an explicit ``inertia = [Ixx, Iyy, Izz, Ixy, Ixz, Iyz]``
[kg m²] about the centre of mass (in Σ_i, or in the frame ``inertia_rpy`` turns Σ_i to),
checked positive definite and within the triangle inequalities; or no mass at all (the
kinematics only: ``ppp-pin model``); its centre of mass ``com``;
an optional ``[base]`` offset (Σ_B to Σ_0), an optional ``[ee]`` offset (Σ_n to Σ_E) and the
gravity. :func:`~ppp_pin.robot.card_urdf.card_to_urdf` writes the URDF whose link frames
*are* the DH frames, as the packaged ``urdf/ppp.urdf`` is built:

- a prismatic joint, and a revolute joint with a_i = 0, has origin A_i(0) and axis
  Rx(α_i)ᵀ z = (0, sin α_i, cos α_i) in the child frame (the z axis of Σ_{i-1});
- a revolute joint with a_i ≠ 0 turns about z_{i-1}, whose line does not pass through the
  origin of Σ_i: the joint's child is a massless link ``<link>_pivot`` at Rz(θ_i) Tz(d_i),
  axis z, and the DH frame is fixed to it by Tx(a_i) Rx(α_i).

So Pinocchio's frame ``link_i`` is B_T_i = A_B A_1(q_1) ... A_i(q_i) at every q, and ``ee`` is
B_T_E. Inertias are those of the solid shapes about their centres (box
I_xx = m (b² + c²)/12 …; cylinder of radius r and length h about its axis m r²/2, across it
m (3 r² + h²)/12), placed at the centre of mass.

Example (an RP robot)::

    name = "rp"
    gravity = [0, 0, -9.81]
    [[joints]]
    name = "q1"
    type = "revolute"
    theta = 0
    alpha = "pi/2"
    a = 0
    d = 0.3
    limits = [-3.0, 3.0]
    effort = 20
    link = { shape = "cylinder", radius = 0.03, length = 0.3, axis = "z",
             center = [0, 0, -0.15], density = 2700 }
"""

from __future__ import annotations

import math
import re
import sys
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ppp_pin.errors import URDFError
from ppp_pin.rotations import dh_transform

__all__ = [
    "AXES",
    "INERTIA_KEYS",
    "JOINT_TYPES",
    "SHAPES",
    "Card",
    "CardError",
    "CardJoint",
    "CardLink",
    "Offset",
    "inertia_matrix",
    "inertia_problem",
    "load_card",
    "matrix_rpy",
    "missing_masses",
    "parse_card",
    "rpy_matrix",
    "urdf_number",
    "urdf_numbers",
]


class CardError(URDFError):
    """A robot card that cannot be read: the message names the key and the valid values."""


JOINT_TYPES = ("revolute", "prismatic")
SHAPES = ("box", "cylinder", "hollow_cylinder", "sphere")
#: The explicit inertia's six numbers, in this order (URDF's ixx ... : the tensor's entries).
INERTIA_KEYS = ("Ixx", "Iyy", "Izz", "Ixy", "Ixz", "Iyz")
AXES = ("x", "y", "z")

_TOP_KEYS = ("name", "description", "gravity", "base", "ee", "joints")
_OFFSET_KEYS = ("theta", "alpha", "a", "d", "xyz", "rpy", "name")
_JOINT_KEYS = (
    "name", "type", "theta", "alpha", "a", "d", "limits", "effort", "velocity", "damping",
    "friction", "link",
)  # fmt: skip
_LINK_KEYS = (
    "name", "shape", "size", "radius", "length", "axis", "center", "mass", "density", "com",
    "color", "inner_radius", "inertia", "inertia_rpy",
)  # fmt: skip
_ANGLE = re.compile(
    r"^\s*([+-])?\s*(\d+(?:\.\d*)?|\.\d+)?\s*\*?\s*pi\s*(?:/\s*(\d+(?:\.\d*)?))?\s*$"
)
_NAME = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")
_COLORS = ("0.18 0.42 0.78 1", "0.93 0.52 0.13 1", "0.25 0.7 0.3 1", "0.6 0.3 0.7 1")


@dataclass(frozen=True)
class Offset:
    """A fixed transform of the chain, as a DH row (θ, α, a, d) or as ``xyz`` [m] + ``rpy``
    [rad] (URDF order: roll about x, pitch about y, yaw about z, fixed axes)."""

    matrix: np.ndarray = field(default_factory=lambda: np.eye(4))
    dh: tuple[float, float, float, float] | None = None
    name: str = ""


@dataclass(frozen=True)
class CardLink:
    """The solid moved by a joint, in the joint's DH frame Σ_i.

    Attributes:
        name: URDF link name (the DH frame Σ_i).
        shape: ``"box"``, ``"cylinder"``, ``"hollow_cylinder"``, ``"sphere"``, or ``""`` (no
            solid: an explicit ``inertia``, or no mass at all).
        size: box edge lengths (x, y, z) [m] along the axes of Σ_i.
        radius, length: cylinder dimensions [m] (sphere: radius); ``axis`` the axis of Σ_i
            it lies along; ``inner_radius`` the bore of a hollow cylinder [m].
        center: centre of the shape in Σ_i [m].
        mass: m [kg] (given, or density × volume); 0 for a link without mass (kinematics only).
        com: centre of mass in Σ_i [m] (default: ``center``).
        inertia: explicit (Ixx, Iyy, Izz, Ixy, Ixz, Iyz) [kg m²] about the centre of mass, the
            tensor's entries (I_xy = −∫ x y dm) in the frame ``inertia_rpy`` [rad] turns Σ_i
            to (URDF roll-pitch-yaw; default 0: the DH frame); None: the shape's.
    """

    name: str
    shape: str
    size: tuple[float, float, float]
    radius: float
    length: float
    axis: str
    center: tuple[float, float, float]
    mass: float
    com: tuple[float, float, float]
    color: str
    inner_radius: float = 0.0
    inertia: tuple[float, float, float, float, float, float] | None = None
    inertia_rpy: tuple[float, float, float] = (0.0, 0.0, 0.0)


@dataclass(frozen=True)
class CardJoint:
    """One DH row with its joint: A_i = Rz(θ) Tz(d) Tx(a) Rx(α), q added to θ or d.

    Attributes:
        name: URDF joint name (also the name of the joint variable).
        type: ``"revolute"`` (q adds to θ [rad]) or ``"prismatic"`` (q adds to d [m]).
        theta, alpha [rad], a, d [m]: the DH row at q = 0.
        lower, upper: joint limits [rad or m].
        effort: force/torque limit [N or N m]; 0 means no limit given (no saturation).
        velocity: speed limit [rad/s or m/s], informational: written into the URDF and
            reported, never enforced by the simulator and never a failure of a run (a run is
            called diverged only on evidence, :mod:`ppp_pin.envelope`).
        damping: viscous friction [N s/m or N m s/rad]; friction: Coulomb [N or N m].
        link: the link it moves.
    """

    name: str
    type: str
    theta: float
    alpha: float
    a: float
    d: float
    lower: float
    upper: float
    effort: float
    velocity: float
    damping: float
    friction: float
    link: CardLink


@dataclass(frozen=True)
class Card:
    """A parsed, validated robot card (see the module docstring for the file format)."""

    name: str
    description: str
    gravity: tuple[float, float, float]
    base: Offset
    joints: tuple[CardJoint, ...]
    ee: Offset
    source: Path | None = None

    @property
    def joint_names(self) -> list[str]:
        """The joint variables, base to tip."""
        return [joint.name for joint in self.joints]


# --- parsing ------------------------------------------------------------------------------


def _where(card: str, key: str) -> str:
    return f"robot card {card}: {key}"


def _unknown(table: Mapping[str, Any], valid: Sequence[str], card: str, where: str) -> None:
    unknown = sorted(set(table) - set(valid))
    if unknown:
        raise CardError(
            f"{_where(card, where)} has unknown key(s) {unknown}; valid keys: {list(valid)}"
        )


def _number(value: Any, card: str, key: str, angle: bool = False) -> float:
    """A finite number; for angles also a string such as ``"pi/2"``, ``"-3*pi/4"``."""
    if isinstance(value, bool):
        value = None
    kind = "a finite number or a multiple of pi such as \"pi/2\"" if angle else "a finite number"
    if angle and isinstance(value, str):
        match = _ANGLE.match(value)
        if match:
            sign, factor, divisor = match.groups()
            if divisor is not None and float(divisor) == 0.0:
                raise CardError(f"{_where(card, key)} divides by zero: {value!r}; must be {kind}")
            number = float(factor or 1.0) * math.pi / float(divisor or 1.0)
            if math.isfinite(number):
                return -number if sign == "-" else number
            raise CardError(f"{_where(card, key)} is out of range: {_shown(value)}; must be {kind}")
    if isinstance(value, (int, float)):
        try:
            number = float(value)
        except OverflowError:  # an integer of hundreds of digits
            number = math.inf
        if math.isfinite(number):
            return number
        raise CardError(f"{_where(card, key)} is out of range: {_shown(value)}; must be {kind}")
    raise CardError(f"{_where(card, key)} must be {kind}, got {_shown(value)}")


def _shown(value: Any, size: int = 60) -> str:
    """``repr(value)``, cut to ``size`` characters (a number of 400 digits is not repeated)."""
    text = repr(value)
    return text if len(text) <= size else f"{text[: size - 15]}... ({len(text)} characters)"


def _triple(value: Any, card: str, key: str, angle: bool = False) -> tuple[float, float, float]:
    if not isinstance(value, (list, tuple)) or len(value) != 3:
        raise CardError(f"{_where(card, key)} must be a list of 3 numbers, got {value!r}")
    x, y, z = (_number(v, card, f"{key}[{i}]", angle) for i, v in enumerate(value))
    return x, y, z


def _positive(value: Any, card: str, key: str) -> float:
    number = _number(value, card, key)
    if number <= 0.0:
        raise CardError(f"{_where(card, key)} must be > 0, got {value!r}")
    return number


def _name(value: Any, card: str, key: str) -> str:
    if not isinstance(value, str) or not _NAME.match(value):
        raise CardError(
            f"{_where(card, key)} must be a name of letters, digits and '_' "
            f"(not starting with a digit), got {value!r}"
        )
    return value


def rpy_matrix(rpy: Sequence[float]) -> np.ndarray:
    """R = Rz(yaw) Ry(pitch) Rx(roll), URDF's fixed-axis roll-pitch-yaw."""
    r, p, y = rpy
    cr, sr, cp, sp, cy, sy = (math.cos(r), math.sin(r), math.cos(p), math.sin(p), math.cos(y),
                              math.sin(y))  # fmt: skip
    return np.array(
        [
            [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
            [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
            [-sp, cp * sr, cp * cr],
        ]
    )


def matrix_rpy(R: np.ndarray) -> tuple[float, float, float]:
    """URDF roll-pitch-yaw of a rotation matrix (inverse of :func:`rpy_matrix`)."""
    pitch = math.atan2(-R[2, 0], math.hypot(R[0, 0], R[1, 0]))
    if math.hypot(R[0, 0], R[1, 0]) < 1e-12:  # gimbal lock: put it all in roll
        return math.atan2(-R[1, 2], R[1, 1]), pitch, 0.0
    return math.atan2(R[2, 1], R[2, 2]), pitch, math.atan2(R[1, 0], R[0, 0])


def _offset(table: Any, card: str, key: str, default_name: str) -> Offset:
    if table is None:
        return Offset(name=default_name)
    if not isinstance(table, Mapping):
        raise CardError(f"{_where(card, key)} must be a table, got {table!r}")
    _unknown(table, _OFFSET_KEYS, card, key)
    name = _name(table.get("name", default_name), card, f"{key}.name")
    dh_keys = [k for k in ("theta", "alpha", "a", "d") if k in table]
    pose_keys = [k for k in ("xyz", "rpy") if k in table]
    if dh_keys and pose_keys:
        raise CardError(
            f"{_where(card, key)} is either a DH row (theta, alpha, a, d) or a pose (xyz, rpy), "
            f"got both {dh_keys} and {pose_keys}"
        )
    if dh_keys:
        theta, alpha, a, d = (
            _number(table.get(k, 0.0), card, f"{key}.{k}", angle=k in ("theta", "alpha"))
            for k in ("theta", "alpha", "a", "d")
        )
        return Offset(dh_transform(theta, alpha, a, d), (theta, alpha, a, d), name)
    matrix = np.eye(4)
    matrix[:3, :3] = rpy_matrix(_triple(table.get("rpy", [0, 0, 0]), card, f"{key}.rpy", True))
    matrix[:3, 3] = _triple(table.get("xyz", [0, 0, 0]), card, f"{key}.xyz")
    return Offset(matrix, None, name)


def _volume(
    shape: str, size: Sequence[float], radius: float, length: float, inner: float = 0.0
) -> float:
    """The solid's volume [m³]."""
    if shape == "box":
        return size[0] * size[1] * size[2]
    if shape == "sphere":
        return 4.0 / 3.0 * math.pi * radius**3
    return math.pi * (radius**2 - inner**2) * length


def inertia_matrix(values: Sequence[float]) -> np.ndarray:
    """The symmetric tensor of (Ixx, Iyy, Izz, Ixy, Ixz, Iyz) [kg m²], (3, 3)."""
    ixx, iyy, izz, ixy, ixz, iyz = (float(v) for v in values)
    return np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])


def inertia_problem(values: Sequence[float]) -> str | None:
    """Why (Ixx, Iyy, Izz, Ixy, Ixz, Iyz) is not a rigid body's inertia about its centre of
    mass, or None: it must be positive definite (principal moments λ > 0) and each principal
    moment at most the sum of the other two (λ1 + λ2 ≥ λ3, the triangle inequality; also
    Ixx + Iyy ≥ Izz ... for the diagonal)."""
    ixx, iyy, izz = (float(v) for v in values[:3])
    moments = np.linalg.eigvalsh(inertia_matrix(values))
    tol = 1e-9 * max(float(np.abs(moments).max()), 1e-300)
    if moments[0] <= tol:
        return (
            f"it is not positive definite: its principal moments are "
            f"{[float(f'{m:.6g}') for m in moments]} kg m^2 (all must be > 0)"
        )
    for (a, b, c), (na, nb, nc) in (
        ((ixx, iyy, izz), ("Ixx", "Iyy", "Izz")),
        ((ixx, izz, iyy), ("Ixx", "Izz", "Iyy")),
        ((iyy, izz, ixx), ("Iyy", "Izz", "Ixx")),
    ):
        if a + b < c - tol:
            return f"it violates the triangle inequality {na} + {nb} >= {nc}: {a:g} + {b:g} < {c:g}"
    l1, l2, l3 = (float(m) for m in moments)
    if l1 + l2 < l3 - tol:
        return (
            f"it violates the triangle inequality of its principal moments l1 + l2 >= l3: "
            f"{l1:.6g} + {l2:.6g} < {l3:.6g}"
        )
    return None


def _explicit_inertia(table: Mapping[str, Any], card: str, key: str, name: str) -> Any:
    """``inertia = [Ixx, Iyy, Izz, Ixy, Ixz, Iyz]`` (or a table of those keys), checked."""
    value = table["inertia"]
    if isinstance(value, Mapping):
        _unknown(value, INERTIA_KEYS, card, f"{key}.inertia")
        value = [value.get(k, 0.0) for k in INERTIA_KEYS]
    if not isinstance(value, (list, tuple)) or len(value) != 6:
        raise CardError(
            f"{_where(card, key)}.inertia must be [Ixx, Iyy, Izz, Ixy, Ixz, Iyz] [kg m^2] about "
            f"the centre of mass (or a table of those keys), got {value!r}"
        )
    numbers = tuple(_number(v, card, f"{key}.inertia[{i}]") for i, v in enumerate(value))
    problem = inertia_problem(numbers)
    if problem:
        raise CardError(
            f"{_where(card, key)}.inertia of link {name!r} is not physical: {problem}"
        )
    return numbers


def _link(table: Any, card: str, key: str, default_name: str, index: int) -> CardLink:
    if not isinstance(table, Mapping):
        raise CardError(
            f"{_where(card, key)} must be a table with shape, dimensions and mass or density "
            f"(or mass and inertia), got {table!r}"
        )
    _unknown(table, _LINK_KEYS, card, key)
    name = _name(table.get("name", default_name), card, f"{key}.name")
    shape = table.get("shape", "")
    if shape not in SHAPES and not (shape == "" and "shape" not in table):
        raise CardError(f"{_where(card, key)}.shape must be one of {list(SHAPES)}, got {shape!r}")
    size: tuple[float, float, float] = (0.0, 0.0, 0.0)
    radius = length = inner = 0.0
    axis = "z"
    given = set(table)
    if shape == "box":
        extra = sorted({"radius", "length", "axis", "inner_radius"} & given)
        if extra:
            raise CardError(f"{_where(card, key)}: a box takes size = [x, y, z], not {extra}")
        size = _triple(table.get("size"), card, f"{key}.size")
        if min(size) <= 0.0:
            raise CardError(f"{_where(card, key)}.size must be > 0 [m], got {list(size)}")
    elif shape == "sphere":
        extra = sorted({"size", "length", "axis", "inner_radius"} & given)
        if extra:
            raise CardError(f"{_where(card, key)}: a sphere takes radius, not {extra}")
        radius = _positive(table.get("radius"), card, f"{key}.radius")
    elif shape:
        takes = "radius, inner_radius, length, axis" if shape == "hollow_cylinder" else (
            "radius, length, axis")
        extra = sorted(({"size"} | ({"inner_radius"} if shape == "cylinder" else set())) & given)
        if extra:
            raise CardError(f"{_where(card, key)}: a {shape} takes {takes}; not {extra}")
        radius = _positive(table.get("radius"), card, f"{key}.radius")
        length = _positive(table.get("length"), card, f"{key}.length")
        if shape == "hollow_cylinder":
            inner = _positive(table.get("inner_radius"), card, f"{key}.inner_radius")
            if not inner < radius:
                raise CardError(
                    f"{_where(card, key)}.inner_radius must be < radius ({radius:g} m), got "
                    f"{table.get('inner_radius')!r}"
                )
        axis = table.get("axis", "z")
        if axis not in AXES:
            raise CardError(f"{_where(card, key)}.axis must be one of {list(AXES)}, got {axis!r}")
    else:
        extra = sorted({"size", "radius", "length", "axis", "inner_radius", "density"} & given)
        if extra:
            raise CardError(
                f"{_where(card, key)} has {extra} but no shape: give shape = one of "
                f"{list(SHAPES)}, or only mass, com and inertia"
            )
    center = _triple(table.get("center", [0, 0, 0]), card, f"{key}.center")
    if "mass" in given and "density" in given:
        raise CardError(
            f"{_where(card, key)} needs exactly one of mass [kg] or density [kg/m^3], "
            "got both"
        )
    if "inertia" in given and "mass" not in given:
        raise CardError(f"{_where(card, key)}: an explicit inertia needs the mass [kg] too")
    if not shape and "mass" in given and "inertia" not in given:
        raise CardError(
            f"{_where(card, key)} has a mass but neither a shape nor an inertia: give shape = "
            f"one of {list(SHAPES)} or inertia = [Ixx, Iyy, Izz, Ixy, Ixz, Iyz]"
        )
    if "mass" in given:
        mass = _positive(table["mass"], card, f"{key}.mass")
    elif "density" in given:
        mass = _positive(table["density"], card, f"{key}.density") * _volume(
            shape, size, radius, length, inner
        )
    else:
        mass = 0.0  # no mass given: the card's kinematics only (``ppp-pin model``)
    inertia = _explicit_inertia(table, card, key, name) if "inertia" in given else None
    if "inertia_rpy" in given and inertia is None:
        raise CardError(f"{_where(card, key)}.inertia_rpy orients an explicit inertia: give one")
    inertia_rpy = _triple(table.get("inertia_rpy", [0, 0, 0]), card, f"{key}.inertia_rpy", True)
    com = _triple(table.get("com", list(center)), card, f"{key}.com")
    color = _color(table.get("color", _COLORS[index % len(_COLORS)]), card, f"{key}.color")
    return CardLink(name, shape, size, radius, length, axis, center, mass, com, color, inner,
                    inertia, inertia_rpy)  # fmt: skip


def _color(value: Any, card: str, key: str) -> str:
    """``"r g b a"``: four numbers in [0, 1], written back in the URDF's number format (so the
    text of the card never reaches the URDF as it was typed)."""
    refused = CardError(f"{_where(card, key)} must be 'r g b a' (4 numbers in [0, 1]), "
                        f"got {_shown(value)}")
    if not isinstance(value, str) or len(value.split()) != 4:
        raise refused
    try:
        channels = [float(token) for token in value.split()]
    except ValueError:
        raise refused from None
    if not all(0.0 <= channel <= 1.0 for channel in channels):
        raise refused
    return urdf_numbers(channels)


def _joint(table: Any, card: str, index: int) -> CardJoint:
    key = f"joints[{index}]"
    if not isinstance(table, Mapping):
        raise CardError(f"{_where(card, key)} must be a table, got {table!r}")
    _unknown(table, _JOINT_KEYS, card, key)
    for required in ("name", "type", "limits"):
        if required not in table:
            raise CardError(f"{_where(card, key)} lacks the key {required!r}")
    name = _name(table["name"], card, f"{key}.name")
    kind = table["type"]
    if kind not in JOINT_TYPES:
        raise CardError(
            f"{_where(card, key)}.type must be one of {list(JOINT_TYPES)}, got {kind!r}"
        )
    theta, alpha, a, d = (
        _number(table.get(k, 0.0), card, f"{key}.{k}", angle=k in ("theta", "alpha"))
        for k in ("theta", "alpha", "a", "d")
    )
    limits = table["limits"]
    if not isinstance(limits, (list, tuple)) or len(limits) != 2:
        raise CardError(f"{_where(card, key)}.limits must be [lower, upper], got {limits!r}")
    lower, upper = (_number(v, card, f"{key}.limits", angle=kind == "revolute") for v in limits)
    if not lower < upper:
        raise CardError(f"{_where(card, key)}.limits must have lower < upper, got {limits!r}")
    values = {}
    for k in ("effort", "velocity", "damping", "friction"):
        values[k] = _number(table.get(k, 0.0 if k != "velocity" else 1.0), card, f"{key}.{k}")
        if values[k] < 0.0:
            raise CardError(f"{_where(card, key)}.{k} must be >= 0, got {table[k]!r}")
    # no [joints.link]: a link without mass (a week-1 card: kinematics only)
    link = _link(table.get("link", {}), card, f"{key}.link", f"link{index + 1}", index)
    return CardJoint(name, kind, theta, alpha, a, d, lower, upper, values["effort"],
                     values["velocity"], values["damping"], values["friction"], link)  # fmt: skip


def missing_masses(card: Card) -> str | None:
    """Why the card's dynamics are undefined, naming its keys, or None.

    Joint i moves the links of joints i..n; when none of them has a mass, B(q) is singular.
    Those are the joints after the last link with mass: their ``joints[k].link`` tables need
    a mass plus a shape or an inertia.
    """
    masses = [joint.link.mass for joint in card.joints]
    first = max((i + 1 for i, mass in enumerate(masses) if mass > 0.0), default=0)
    if first == len(masses):
        return None
    keys = ", ".join(f"joints[{i}].link" for i in range(first, len(masses)))
    joint = card.joints[first].name
    return (
        f"robot card {card.source or card.name}: {keys} "
        f"need{'s' if first == len(masses) - 1 else ''} mass plus a shape or an inertia (joint "
        f"{joint!r} moves no mass, so its dynamics are undefined: B(q) is singular)"
    )


def parse_card(data: Mapping[str, Any], source: str | Path | None = None) -> Card:
    """Validate the TOML data of a card; raises :class:`CardError` naming the key at fault."""
    card = str(source) if source is not None else "<data>"
    if not isinstance(data, Mapping):
        raise CardError(f"robot card {card} must be a table, got {data!r}")
    _unknown(data, _TOP_KEYS, card, "the top level")
    name = _name(data.get("name", Path(card).stem if source else "robot"), card, "name")
    description = data.get("description", "")
    if not isinstance(description, str):
        raise CardError(f"{_where(card, 'description')} must be a string, got {description!r}")
    gravity = _triple(data.get("gravity", [0.0, 0.0, -9.81]), card, "gravity")
    joints_data = data.get("joints")
    if not isinstance(joints_data, list) or not joints_data:
        raise CardError(
            f"{_where(card, 'joints')} must be one or more [[joints]] tables (one per DH row), "
            f"got {joints_data!r}"
        )
    joints = tuple(_joint(table, card, i) for i, table in enumerate(joints_data))
    base = _offset(data.get("base"), card, "base", "link0")
    ee = _offset(data.get("ee"), card, "ee", "ee")
    names = ["base_link", base.name, ee.name]
    for joint in joints:
        names += [joint.link.name]
        if joint.type == "revolute" and joint.a != 0.0:
            names.append(f"{joint.link.name}_pivot")
    duplicated = sorted({n for n in names if names.count(n) > 1})
    joint_names = [joint.name for joint in joints]
    duplicated_joints = sorted({n for n in joint_names if joint_names.count(n) > 1})
    if duplicated or duplicated_joints:
        raise CardError(
            f"robot card {card}: link and joint names must be unique, repeated: "
            f"{duplicated + duplicated_joints} (link names: {names})"
        )
    return Card(name, description, gravity, base, joints, ee,
                Path(source) if source is not None else None)  # fmt: skip


def _toml() -> Any:
    if sys.version_info >= (3, 11):
        import tomllib
    else:  # pragma: no cover - Python 3.10
        import tomli as tomllib
    return tomllib


def load_card(path: str | Path) -> Card:
    """Read and validate the robot card at ``path`` (a ``.toml`` file)."""
    try:
        file = Path(path).expanduser()
        text = file.read_text(encoding="utf-8")
    except (OSError, ValueError, TypeError) as exc:
        raise CardError(f"cannot read robot card {path!r}: {exc}") from exc
    toml = _toml()
    try:
        data = toml.loads(text)
    except toml.TOMLDecodeError as exc:
        raise CardError(f"robot card {file} is not valid TOML: {exc}") from exc
    return parse_card(data, file.resolve())


def urdf_number(value: float) -> str:
    """A number as a card's URDF writes it: the shortest text that reads back as the same
    float (so that π/2 keeps all its digits), round-off below 1e-15 (cos π/2) written as 0."""
    value = float(value)
    if abs(value) < 1e-15:
        return "0"
    text = repr(value)
    return text[:-2] if text.endswith(".0") else text


def urdf_numbers(values: Sequence[float]) -> str:
    """Numbers as :func:`urdf_number` writes them, space-separated (a URDF ``xyz``, ``rgba``)."""
    return " ".join(urdf_number(v) for v in values)
