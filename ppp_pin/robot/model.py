"""Loading a URDF robot: a thin holder of Pinocchio's model, data and geometry.

The robot object carries no kinematics, dynamics, plotting or viewing of its own: those are
free functions in :mod:`ppp_pin.kinematics`, :mod:`ppp_pin.dynamics`, :mod:`ppp_pin.plotting`
and :mod:`ppp_pin.viewer` that take a robot.
"""

from __future__ import annotations

import hashlib
import os
import xml.etree.ElementTree as ET
from collections import OrderedDict
from collections.abc import Sequence
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin

from ppp_pin.errors import DimensionError, FrameNotFoundError, InvalidArgumentError, URDFError

__all__ = [
    "JOINT_QUANTITY_UNITS",
    "ROBOT_CACHE",
    "Robot",
    "RobotCache",
    "angles_from_q",
    "check_dynamics",
    "configuration",
    "data_dir",
    "effort_limit_notes",
    "example_robot_data_dir",
    "joint_quantity_units",
    "load_robot",
    "q_from_angles",
    "urdf_path",
]


def data_dir() -> Path:
    """The folder of the packaged URDF files (inside the wheel, or the repository's ``urdf/``)."""
    packaged = Path(str(resources.files("ppp_pin"))) / "urdf"
    if packaged.is_dir():
        return packaged
    return Path(__file__).resolve().parent.parent / "urdf"


def urdf_path(name: str = "ppp") -> Path:
    """Path of a packaged URDF: ``"ppp"`` (the report's robot) or ``"link1dof"`` (section 8)."""
    path = data_dir() / f"{name}.urdf"
    if not path.is_file():
        valid = sorted(p.stem for p in data_dir().glob("*.urdf"))
        raise URDFError(f"no packaged URDF named {name!r}; packaged: {valid}")
    return path


def example_robot_data_dir() -> Path:
    """``share`` folder of the example-robot-data wheel (pass it as ``package_dirs``).

    example-robot-data 6 ships robot files only, under ``cmeel.prefix/share/example-robot-data``.
    """
    import importlib.util

    spec = importlib.util.find_spec("cmeel")
    candidates = []
    if spec is not None and spec.submodule_search_locations:
        for location in spec.submodule_search_locations:
            candidates.append(Path(location).parent / "cmeel.prefix" / "share")
    import site

    for base in [*site.getsitepackages(), site.getusersitepackages()]:
        candidates.append(Path(base) / "cmeel.prefix" / "share")
    for candidate in candidates:
        if (candidate / "example-robot-data" / "robots").is_dir():
            return candidate
    raise URDFError("example-robot-data is not installed (pip install example-robot-data)")


@dataclass(frozen=True, eq=False)
class Robot:
    """A URDF robot: Pinocchio model, data, geometry models and the end-effector frame.

    Attributes:
        model: Pinocchio's kinematic tree with inertias and limits.
        data: Pinocchio's work space for ``model`` (mutated by every algorithm call).
        visual_model, collision_model: Pinocchio geometry models (may be empty).
        ee_frame: name of the end-effector frame.
        ee_frame_id: its index in ``model.frames``.
        urdf: path of the URDF file the robot was built from.
        package_dirs: folders searched for ``package://`` meshes.
        locked_joints: joints of the URDF fixed at their neutral value (e.g. a gripper's
            fingers); ``load_robot(urdf, ee_frame, package_dirs, locked_joints)`` rebuilds it.
    """

    model: pin.Model
    data: pin.Data
    visual_model: pin.GeometryModel
    collision_model: pin.GeometryModel
    ee_frame: str
    ee_frame_id: int
    urdf: Path
    package_dirs: tuple[str, ...] = field(default=())
    locked_joints: tuple[str, ...] = field(default=())

    @property
    def name(self) -> str:
        """The URDF's robot name (``"ppp"`` for the report's robot)."""
        return self.model.name

    @property
    def nq(self) -> int:
        """Size of the configuration vector."""
        return self.model.nq

    @property
    def nv(self) -> int:
        """Number of degrees of freedom (size of the velocity vector)."""
        return self.model.nv

    @property
    def q_lower(self) -> np.ndarray:
        """Lower joint position limits [m or rad], (nq,)."""
        return np.array(self.model.lowerPositionLimit, dtype=float)

    @property
    def q_upper(self) -> np.ndarray:
        """Upper joint position limits [m or rad], (nq,)."""
        return np.array(self.model.upperPositionLimit, dtype=float)

    @property
    def effort_limit(self) -> np.ndarray:
        """Joint effort limits [N or N m], (nv,); ``inf`` where the URDF gives none.

        A URDF ``effort="0"`` or a ``<limit>`` without ``effort`` (hand-written files often
        have them) means "no limit given", not a zero torque limit: such a joint is not
        saturated.
        """
        limit = np.array(self.model.effortLimit, dtype=float)
        return np.where(limit > 0.0, limit, np.inf)

    @property
    def unlimited_effort_joints(self) -> list[str]:
        """Joints whose URDF gives no effort limit (0 or absent): they are not saturated."""
        names = _velocity_names(self.model)
        return [name for name, limit in zip(names, self.model.effortLimit) if not limit > 0.0]

    @property
    def joint_names(self) -> list[str]:
        """Names of the moving joints, in configuration order."""
        pairs = zip(self.model.names[1:], self.model.joints[1:])
        return [name for name, joint in pairs if joint.nv > 0]

    @property
    def joint_units(self) -> list[str]:
        """Unit of each velocity coordinate: ``"m"`` for prismatic, ``"rad"`` otherwise."""
        units: list[str] = []
        for joint in self.model.joints[1:]:
            unit = "m" if joint.shortname().startswith("JointModelP") else "rad"
            units.extend([unit] * joint.nv)
        return units

    def frame_id(self, name: str) -> int:
        """Index of frame ``name``; raises :class:`FrameNotFoundError` listing valid names."""
        if not isinstance(name, str) or not self.model.existFrame(name):
            valid = [frame.name for frame in self.model.frames]
            raise FrameNotFoundError(f"no frame {name!r} in {self.name!r}; {_frames(valid, name)}")
        return self.model.getFrameId(name)

    def neutral(self) -> np.ndarray:
        """The neutral configuration (q = 0 for the PPP)."""
        return np.array(pin.neutral(self.model), dtype=float)


#: The unit of a joint quantity on a prismatic (``"m"``) and a revolute (``"rad"``) coordinate
#: (:attr:`Robot.joint_units`): the one table every label of a joint quantity reads.
JOINT_QUANTITY_UNITS: dict[str, dict[str, str]] = {
    "position": {"m": "m", "rad": "rad"},
    "velocity": {"m": "m/s", "rad": "rad/s"},
    "acceleration": {"m": "m/s²", "rad": "rad/s²"},
    "effort": {"m": "N", "rad": "N m"},
    "stiffness": {"m": "N/m", "rad": "N m/rad"},
    "damping": {"m": "N s/m", "rad": "N m s/rad"},
}


def joint_quantity_units(joint_units: Sequence[str], quantity: str) -> list[str]:
    """The unit of ``quantity`` (a key of :data:`JOINT_QUANTITY_UNITS`) for each joint unit
    ``"m"`` / ``"rad"`` of ``joint_units``; an unknown joint unit gives both ("N or N m")."""
    table = JOINT_QUANTITY_UNITS[quantity]
    either = f"{table['m']} or {table['rad']}"
    return [table.get(unit, either) for unit in joint_units]


_JOINT_TYPES = ("revolute", "continuous", "prismatic", "fixed", "floating", "planar")
_MOVING = ("revolute", "continuous", "prismatic")


def _velocity_names(model: pin.Model) -> list[str]:
    """The joint name of each velocity coordinate."""
    names: list[str] = []
    for name, joint in zip(model.names[1:], model.joints[1:]):
        names.extend([name] * joint.nv)
    return names


def effort_limit_notes(robot: Robot) -> list[str]:
    """A note for a result's notes when some joints have no effort limit in the URDF (0 or
    absent): they are not saturated, rather than held at a zero torque."""
    names = robot.unlimited_effort_joints
    if not names:
        return []
    return [
        f"effort limits: the URDF gives none for joint(s) {', '.join(names)} (effort 0 or "
        "absent): their torques are not saturated"
    ]


def configuration(robot: Robot, q: Any, name: str = "q") -> np.ndarray:
    """The Pinocchio configuration (nq,) of joint values ``q`` [m or rad].

    ``q`` holds one value per degree of freedom (nv): a continuous joint takes its angle θ
    [rad], stored internally as the pair (cos θ, sin θ). A configuration of nq entries is
    accepted too, if each continuous joint's pair has unit norm (within 1e-6): ``[0, 0]`` is
    refused rather than read as a degenerate rotation. For a robot without continuous joints
    nq = nv and this is the plain finite-vector check.

    Raises:
        DimensionError: ``q`` has neither nv nor nq entries.
        NonFiniteError: ``q`` holds NaN or infinity.
        InvalidArgumentError: a continuous joint's (cos, sin) pair is not of unit norm.
    """
    from ppp_pin import _validate

    model = robot.model
    if model.nq == model.nv:
        return _validate.vector(name, q, model.nq)
    array = np.asarray(q, dtype=float) if _sized(q, model.nv) else None
    if array is not None:
        return q_from_angles(robot, _validate.vector(name, array, model.nv))
    values = _validate.vector(name, q, model.nq) if _sized(q, model.nq) else None
    if values is None:
        raise DimensionError(
            f"{name} must hold {model.nv} joint values (angles [rad] for continuous joints) "
            f"or a configuration of {model.nq} entries; got {np.shape(q)}"
        )
    for joint_name, joint in zip(model.names[1:], model.joints[1:]):
        if joint.nq == 2 and joint.nv == 1:
            pair = values[joint.idx_q : joint.idx_q + 2]
            if abs(np.hypot(*pair) - 1.0) > 1e-6:
                raise InvalidArgumentError(
                    f"{name}: continuous joint {joint_name!r} takes an angle [rad]; its "
                    f"(cos, sin) pair {pair.tolist()} does not have unit norm (give the "
                    f"{model.nv} joint angles instead)"
                )
    return values


def _sized(value: Any, size: int) -> bool:
    try:
        return int(np.size(value)) == size
    except (TypeError, ValueError):
        return False


def q_from_angles(robot: Robot, angles: Any) -> np.ndarray:
    """Joint values (nv,) [m or rad] to Pinocchio's configuration (nq,): each continuous
    joint's angle θ becomes (cos θ, sin θ); other joints are copied."""
    from ppp_pin import _validate

    model = robot.model
    angles = _validate.vector("angles", angles, model.nv)
    q = np.empty(model.nq)
    for joint in model.joints[1:]:
        value = angles[joint.idx_v : joint.idx_v + joint.nv]
        if joint.nq == 2 and joint.nv == 1:
            q[joint.idx_q : joint.idx_q + 2] = np.cos(value[0]), np.sin(value[0])
        elif joint.nq == joint.nv:
            q[joint.idx_q : joint.idx_q + joint.nq] = value
        else:
            raise InvalidArgumentError(
                f"joint {model.names[joint.id]!r} ({joint.shortname()}) has no angle form"
            )
    return q


def angles_from_q(robot: Robot, q: Any) -> np.ndarray:
    """Pinocchio's configuration (nq,) to joint values (nv,): θ = atan2(sin, cos) for each
    continuous joint (the inverse of :func:`q_from_angles`)."""
    from ppp_pin import _validate

    model = robot.model
    q = _validate.vector("q", q, model.nq)
    angles = np.empty(model.nv)
    for joint in model.joints[1:]:
        value = q[joint.idx_q : joint.idx_q + joint.nq]
        if joint.nq == 2 and joint.nv == 1:
            angles[joint.idx_v] = np.arctan2(value[1], value[0])
        else:
            angles[joint.idx_v : joint.idx_v + joint.nv] = value
    return angles


def _numbers(text: str | None, count: int, what: str, path: Path) -> None:
    """Raise URDFError unless ``text`` holds ``count`` finite numbers."""
    try:
        values = [float(token) for token in (text or "").split()]
    except ValueError:
        values = []
    if len(values) != count or not all(np.isfinite(values)):
        raise URDFError(f"URDF file {path}: {what} must be {count} finite number(s), got {text!r}")


def _check_urdf_file(path: Path) -> None:
    """Check the structure urdfdom needs, so that a bad file gets a message naming the fault."""
    if not path.is_file():
        raise URDFError(f"URDF file not found: {path}")
    try:
        root = ET.parse(path).getroot()
    except ET.ParseError as exc:
        raise URDFError(f"URDF file {path} is not well-formed XML: {exc}") from exc
    if root.tag != "robot":
        raise URDFError(f"URDF file {path} has root <{root.tag}>, expected <robot>")
    if root.find("link") is None:
        raise URDFError(f"URDF file {path} has no <link>")
    links = {link.get("name") for link in root.findall("link")}
    for link in root.findall("link"):
        name = link.get("name")
        inertial = link.find("inertial")
        if inertial is None:
            continue
        mass = inertial.find("mass")
        mass_text = None if mass is None else mass.get("value")
        _numbers(mass_text, 1, f"link {name!r} mass", path)
        if float(str(mass_text)) < 0.0:
            raise URDFError(
                f"URDF file {path}: link {name!r} mass must be >= 0 [kg], got {mass_text}"
            )
        inertia = inertial.find("inertia")
        if inertia is not None:
            for key in ("ixx", "ixy", "ixz", "iyy", "iyz", "izz"):
                _numbers(inertia.get(key, "0"), 1, f"link {name!r} inertia {key}", path)
    for joint in root.findall("joint"):
        name, kind = joint.get("name"), joint.get("type")
        if kind not in _JOINT_TYPES:
            raise URDFError(
                f"URDF file {path}: joint {name!r} has type {kind!r}; valid: {list(_JOINT_TYPES)}"
            )
        for tag in ("parent", "child"):
            element = joint.find(tag)
            link = None if element is None else element.get("link")
            if link not in links:
                raise URDFError(
                    f"URDF file {path}: joint {name!r} {tag} link {link!r} is not a <link> "
                    f"of the file; links are {sorted(links)}"
                )
        if kind in ("revolute", "prismatic") and joint.find("limit") is None:
            raise URDFError(f"URDF file {path}: {kind} joint {name!r} has no <limit>")
        origin = joint.find("origin")
        if origin is not None:
            for key in ("xyz", "rpy"):
                _numbers(origin.get(key, "0 0 0"), 3, f"joint {name!r} origin {key}", path)
        _check_joint_axis_and_limits(joint, path)
    _check_tree(root, links, path)


def _check_joint_axis_and_limits(joint: ET.Element, path: Path) -> None:
    """A moving joint needs a non-zero axis and limits with lower <= upper."""
    name, kind = joint.get("name"), joint.get("type")
    if kind not in ("revolute", "continuous", "prismatic"):
        return
    axis = joint.find("axis")
    if axis is not None:
        text = axis.get("xyz", "1 0 0")
        _numbers(text, 3, f"joint {name!r} axis xyz", path)
        if not any(float(token) for token in text.split()):
            raise URDFError(f"URDF file {path}: joint {name!r} has a zero axis {text!r}")
    limit = joint.find("limit")
    if limit is None:
        return
    bounds = {}
    for key in ("lower", "upper", "effort", "velocity"):
        if limit.get(key) is not None:
            _numbers(limit.get(key), 1, f"joint {name!r} limit {key}", path)
            bounds[key] = float(limit.get(key))
    if kind != "continuous" and bounds.get("lower", 0.0) > bounds.get("upper", 0.0):
        raise URDFError(
            f"URDF file {path}: joint {name!r} has limit lower={bounds.get('lower', 0.0):g} "
            f"> upper={bounds.get('upper', 0.0):g}"
        )
    for key in ("effort", "velocity"):
        if bounds.get(key, 0.0) < 0.0:
            raise URDFError(
                f"URDF file {path}: joint {name!r} limit {key} must be >= 0, got {bounds[key]:g}"
            )


def _check_tree(root: ET.Element, links: set[str | None], path: Path) -> None:
    """The links must form one tree: one root, each other link the child of exactly one joint."""
    parent_of: dict[str, str] = {}
    for joint in root.findall("joint"):
        child = str(joint.find("child").get("link"))  # type: ignore[union-attr]  # checked above
        parent = str(joint.find("parent").get("link"))  # type: ignore[union-attr]
        if child in parent_of:
            raise URDFError(
                f"URDF file {path}: link {child!r} is the child of two joints; "
                "a URDF must be a tree (closed kinematic loops are not supported)"
            )
        parent_of[child] = parent
    roots = sorted(str(link) for link in links if link not in parent_of)
    if len(roots) != 1:
        raise URDFError(
            f"URDF file {path}: the links must form one tree with one root link, "
            f"found root links {roots}"
        )
    checked: set[str] = set()  # links whose way up ends at the root: each is walked once
    for link in parent_of:
        chain, seen = [link], {link}
        while chain[-1] in parent_of and chain[-1] not in checked:
            chain.append(parent_of[chain[-1]])
            if chain[-1] in seen:
                loop = chain[chain.index(chain[-1]):]
                raise URDFError(
                    f"URDF file {path}: the joints form a loop through {_few(loop)}"
                )
            seen.add(chain[-1])
        checked.update(chain)


def _frames(valid: Sequence[str], asked: Any) -> str:
    """``frames are [...]`` for a message, a long list cut (with the closest names first)."""
    import difflib

    close = difflib.get_close_matches(str(asked), valid, n=3) if len(valid) > 40 else []
    hint = f"closest: {close}; " if close else ""
    return f"{hint}frames are {_few(valid, 40)}"


def _few(names: Sequence[Any], shown: int = 12) -> str:
    """A list of names as text, the first ``shown`` of a long one and how many more."""
    names = list(names)
    if len(names) <= shown:
        return str(names)
    return f"{names[:shown]} ... and {len(names) - shown} more ({len(names)} in all)"


def _inertia_matrix(inertia: ET.Element | None) -> np.ndarray:
    if inertia is None:
        return np.zeros((3, 3))
    keys = ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")
    value = {key: float(inertia.get(key, "0")) for key in keys}
    return np.array(
        [
            [value["ixx"], value["ixy"], value["ixz"]],
            [value["ixy"], value["iyy"], value["iyz"]],
            [value["ixz"], value["iyz"], value["izz"]],
        ]
    )


def _link_mass(link: ET.Element) -> float:
    mass = link.find("inertial/mass")
    return 0.0 if mass is None else float(mass.get("value", "0"))


def _check_inertia(link: ET.Element, path: Path) -> None:
    """The rotational inertia must be physical: principal moments λ ≥ 0 and, for a rigid body,
    each at most the sum of the other two (λ1 ≤ λ2 + λ3, the triangle inequality)."""
    name = link.get("name")
    moments = np.linalg.eigvalsh(_inertia_matrix(link.find("inertial/inertia")))
    tol = 1e-6 * max(float(np.abs(moments).max()), 1e-12)
    problem = None
    if moments.min() < -tol:
        problem = "has a negative principal moment"
    elif moments[2] > moments[0] + moments[1] + tol:
        problem = "violates the triangle inequality (largest > sum of the other two)"
    if problem:
        raise URDFError(
            f"URDF file {path}: link {name!r} has a non-physical inertia: its principal moments "
            f"{[float(f'{m:.6g}') for m in moments]} kg m^2 {problem}; give the <inertia> "
            "(ixx ... izz) of a rigid body about its centre of mass, e.g. a box's "
            "m/12 (b^2 + c^2), ..."
        )


def _with_default_limits(path: Path) -> str | None:
    """The URDF text with ``effort="0"`` / ``velocity="0"`` added where a joint's ``<limit>``
    lacks them (urdfdom refuses such a file; hand-written ones often are so), or None when
    nothing is missing. Effort 0 then means "no limit given" (:attr:`Robot.effort_limit`)."""
    tree = ET.parse(path)
    changed = False
    for limit in tree.getroot().iter("limit"):
        for key in ("effort", "velocity"):
            if limit.get(key) is None:
                limit.set(key, "0")
                changed = True
    return ET.tostring(tree.getroot(), encoding="unicode") if changed else None


def _check_mechanics(path: Path, locked: Sequence[str], masses: bool = True) -> None:
    """What the dynamics need beyond a well-formed file: a fixed base, one serial chain of
    moving joints (fixed branches such as sensor frames are fine), at least one moving joint,
    mass on everything a joint moves (unless ``masses`` is False: kinematics only) and
    physical inertias. ``locked`` joints count as fixed."""
    root = ET.parse(path).getroot()
    links = {str(link.get("name")): link for link in root.findall("link")}
    children: dict[str, list[ET.Element]] = {}
    for joint in root.findall("joint"):
        name, kind = joint.get("name"), joint.get("type")
        if kind in ("floating", "planar"):
            raise URDFError(
                f"URDF file {path}: joint {name!r} is {kind!r}: a {kind} base is not supported "
                "(ppp-pin simulates fixed-base robots); make it a 'fixed' joint or remove it"
            )
        children.setdefault(str(joint.find("parent").get("link")), []).append(joint)  # type: ignore[union-attr]
        mimic = joint.find("mimic")
        if mimic is not None and kind in _MOVING and name not in locked:
            raise URDFError(
                f"URDF file {path}: joint {name!r} mimics joint {mimic.get('joint')!r} "
                "(<mimic>): ppp-pin does not model coupled joints, and would otherwise move "
                "and control it on its own; remove its <mimic> to make it an independent "
                f"joint, or lock it (locked_joints=[{name!r}])"
            )

    def moving(joint: ET.Element) -> bool:
        return joint.get("type") in _MOVING and joint.get("name") not in locked

    def child(joint: ET.Element) -> str:
        return str(joint.find("child").get("link"))  # type: ignore[union-attr]

    def subtree(link: str) -> list[str]:
        found, stack = [], [link]
        while stack:
            found.append(stack.pop())
            stack.extend(child(j) for j in children.get(found[-1], []))
        return found

    # below[link]: (a moving joint below it, the mass of it and its subtree), each link once
    below: dict[str, tuple[bool, float]] = {}
    children_links = {child(j) for joints in children.values() for j in joints}
    roots = [link for link in links if link not in children_links]  # one: _check_tree
    for link in reversed([name for root in roots for name in subtree(root)]):
        joints = children.get(link, [])
        below[link] = (
            any(moving(j) or below[child(j)][0] for j in joints),
            _link_mass(links[link]) + sum(below[child(j)][1] for j in joints),
        )

    def has_moving(link: str) -> bool:
        return below[link][0]

    moving_joints = [j for js in children.values() for j in js if moving(j)]
    if not moving_joints:
        raise URDFError(
            f"URDF file {path} has no moving joint (revolute, continuous or prismatic"
            + (f", after locking {list(locked)}" if locked else "")
            + "): there is nothing to move or control"
        )
    for parent, joints in children.items():
        branches = [j for j in joints if moving(j) or has_moving(child(j))]
        if len(branches) > 1:
            raise URDFError(
                f"URDF file {path}: link {parent!r} branches into {len(branches)} chains of moving "
                f"joints (through joints {[j.get('name') for j in branches]}), so the robot has "
                "several end effectors; ppp-pin needs one serial chain: lock the joints of the "
                "other branches (locked_joints=[...]) or remove them (branches of fixed joints, "
                "such as sensor frames, are fine)"
            )
    for link in links.values():
        if link.find("inertial") is not None:
            _check_inertia(link, path)
    for joint in moving_joints if masses else []:
        if below[child(joint)][1] <= 0.0:
            moved = _few(subtree(child(joint)))
            raise URDFError(
                f"URDF file {path}: joint {joint.get('name')!r} moves links {moved} and none has "
                f"mass, so its dynamics are undefined (B(q) is singular); add an <inertial> with "
                f"<mass value='...'/> > 0 and an <inertia> to link {child(joint)!r}"
            )


def check_dynamics(robot: Robot) -> None:
    """Raise the :class:`URDFError` :func:`load_robot` raises for a robot whose dynamics are
    undefined (a moving joint that moves no mass: add an ``<inertial>``), else nothing."""
    _check_mechanics(robot.urdf, robot.locked_joints)


def _lock_joints(
    model: pin.Model,
    geometries: list[pin.GeometryModel],
    locked_joints: Sequence[str],
    path: Path,
) -> tuple[pin.Model, list[pin.GeometryModel]]:
    """The reduced model (and geometry models) with ``locked_joints`` fixed at neutral."""
    movable = [name for name, joint in zip(model.names[1:], model.joints[1:]) if joint.nv > 0]
    unknown = [name for name in locked_joints if name not in movable]
    if unknown:
        raise URDFError(
            f"cannot lock joint(s) {unknown}: not moving joints of {path.name}; "
            f"its joints are {movable}"
        )
    joint_ids = [model.getJointId(name) for name in locked_joints]
    reduced, reduced_geometries = pin.buildReducedModel(
        model, geometries, joint_ids, pin.neutral(model)
    )
    return reduced, list(reduced_geometries)


def _file_stamp(path: str) -> tuple[int, int, int] | None:
    """(mtime, ctime, size) of a file, None if it is missing: what changes when it is edited
    (ctime also when a copy keeps the modification time)."""
    try:
        stat = os.stat(path)
    except OSError:
        return None
    return stat.st_mtime_ns, stat.st_ctime_ns, stat.st_size


@dataclass(frozen=True)
class _Built:
    """A checked, built URDF: model, visual and collision geometry, and its meshes' stamps."""

    model: pin.Model
    visual: pin.GeometryModel
    collision: pin.GeometryModel
    meshes: tuple[tuple[str, tuple[int, int, int] | None], ...]

    def current(self) -> bool:
        """Whether every mesh file is as it was when the geometry was built."""
        return all(_file_stamp(mesh) == stamp for mesh, stamp in self.meshes)


class RobotCache:
    """Checked, built robots by (URDF path, SHA-256 of its text, package dirs, locked joints).

    An experiment or a test loads the same robot many times, and parsing, checking and
    building it (and its meshes) costs about 1 ms for the PPP and 0.35 s for a UR5 with its
    meshes. :func:`load_robot` asks its ``cache`` (by default :data:`ROBOT_CACHE`): an entry
    is used only while the URDF's text and every mesh file are as when it was built; the
    least recently used entry goes when more than ``size`` are held. A failed build is not
    kept. Every loaded robot gets its own copies of the model and geometry.
    """

    def __init__(self, size: int = 16) -> None:
        self.size = size
        self._entries: OrderedDict[tuple[str, str, tuple[str, ...], tuple[str, ...]], _Built]
        self._entries = OrderedDict()

    def __len__(self) -> int:
        return len(self._entries)

    def clear(self) -> None:
        """Forget every built robot."""
        self._entries.clear()

    def built(
        self, path: Path, dirs: list[str], locked: tuple[str, ...], masses: bool = True
    ) -> _Built:
        """The build of the URDF at ``path``: the kept one if the file's text and meshes are
        unchanged, else a new checked build (kept); ``masses`` as :func:`load_robot`'s
        ``not kinematics_only``."""
        try:
            text = path.read_bytes()
        except OSError as exc:
            raise URDFError(f"URDF file not found: {path}") from exc
        key = (
            str(path),
            hashlib.sha256(text).hexdigest(),
            tuple(str(Path(d).resolve()) for d in dirs),
            locked,
            masses,
        )
        entries = self._entries
        built = entries.get(key)
        if built is None or not built.current():
            built = _build(path, dirs, locked, masses)
            entries[key] = built
            while len(entries) > self.size:
                entries.popitem(last=False)
        entries.move_to_end(key)
        return built


#: The cache :func:`load_robot` uses by default (``load_robot(..., cache=None)`` builds anew;
#: ``ROBOT_CACHE.clear()`` empties it).
ROBOT_CACHE = RobotCache()


def _build(path: Path, dirs: list[str], locked: tuple[str, ...], masses: bool = True) -> _Built:
    """The checked URDF's model and visual and collision geometry, ``locked`` joints fixed."""
    _check_urdf_file(path)
    patched = _with_default_limits(path)
    try:
        if patched is None:
            model = pin.buildModelFromUrdf(str(path))
        else:
            model = pin.buildModelFromXML(patched)
    except (RuntimeError, ValueError) as exc:
        raise URDFError(f"Pinocchio cannot build a model from {path}: {exc}") from exc
    try:
        visual, collision = (
            pin.buildGeomFromUrdf(model, str(path), kind, package_dirs=list(dirs))
            if patched is None
            else pin.buildGeomFromUrdfString(model, patched, kind, package_dirs=list(dirs))
            for kind in (pin.GeometryType.VISUAL, pin.GeometryType.COLLISION)
        )
    except (RuntimeError, ValueError) as exc:
        raise URDFError(
            f"cannot load the geometry of {path} (package_dirs={list(dirs)}): {exc}"
        ) from exc
    if locked:
        model, (visual, collision) = _lock_joints(model, [visual, collision], locked, path)
    _check_mechanics(path, locked, masses)
    meshes = sorted(
        {
            os.path.abspath(obj.meshPath)
            for geometry in (visual, collision)
            for obj in geometry.geometryObjects
            if obj.meshPath and os.path.isfile(obj.meshPath)
        }
    )
    return _Built(model, visual, collision, tuple((m, _file_stamp(m)) for m in meshes))


def _urdf_file(urdf: str | os.PathLike[str]) -> Path:
    """``urdf`` as an absolute path, or URDFError (NUL bytes, a name too long for the OS)."""
    text = os.fspath(urdf)
    if isinstance(text, bytes):
        text = os.fsdecode(text)
    if "\0" in text:
        raise URDFError(f"URDF path {text!r} contains a NUL byte")
    try:
        path = Path(text).expanduser().resolve()
        path.is_file()
    except (OSError, ValueError, RuntimeError) as exc:
        shown = text if len(text) <= 120 else f"{text[:60]}...{text[-40:]} ({len(text)} characters)"
        raise URDFError(f"URDF path {shown!r} cannot be used: {exc.__class__.__name__}: "
                        f"{getattr(exc, 'strerror', None) or exc}") from exc  # fmt: skip
    return path


def _locked(locked_joints: Any) -> tuple[str, ...]:
    """``locked_joints`` as a tuple of distinct joint names, or InvalidArgumentError."""
    if locked_joints is None:
        return ()
    if isinstance(locked_joints, str):
        locked_joints = [locked_joints]
    try:
        names = tuple(locked_joints)
    except TypeError:
        names = None
    if names is None or not all(isinstance(name, str) for name in names):
        raise InvalidArgumentError(
            f"locked_joints must be a list of joint names (strings), got {locked_joints!r}"
        )
    repeated = sorted({name for name in names if names.count(name) > 1})
    if repeated:
        raise InvalidArgumentError(f"locked_joints lists joint(s) {repeated} more than once")
    return names


def load_robot(
    urdf: str | Path | None = None,
    ee_frame: str = "ee",
    package_dirs: Sequence[str | Path] | None = None,
    locked_joints: Sequence[str] | None = None,
    cache: RobotCache | None = ROBOT_CACHE,
    *,
    kinematics_only: bool = False,
) -> Robot:
    """Load a URDF robot with a fixed base.

    Args:
        urdf: path of a URDF file; ``None`` loads the packaged ``urdf/ppp.urdf``.
        ee_frame: name of the end-effector frame (``"ee"`` for the PPP, ``"tool0"`` for a UR5).
        package_dirs: folders searched for ``package://`` meshes; for example-robot-data robots
            :func:`example_robot_data_dir` is added automatically.
        locked_joints: joints to fix at their neutral value, e.g. a Panda's
            ``["panda_finger_joint1", "panda_finger_joint2"]``: the robot is Pinocchio's
            reduced model (``pin.buildReducedModel``, geometry included), whose bodies keep
            their inertias rigidly attached.
        cache: where checked, built robots are kept (:class:`RobotCache`); None builds anew.
        kinematics_only: accept links without mass (a student's first URDF): the kinematics
            are defined, the dynamics not (:func:`check_dynamics` says why); ``ppp-pin model``
            loads so, every simulation loads with masses required.

    Raises:
        URDFError: the file is missing or malformed, or a locked joint is not one of its
            moving joints (the message lists them); or the robot is not a fixed-base serial
            chain with mass (a floating or planar joint, several chains of moving joints, a
            closed loop, no moving joint, a moving subtree without mass, a non-physical
            inertia): the message names the joint or link and what to change.
        InvalidArgumentError: ``locked_joints`` is not a list of distinct joint names.
        FrameNotFoundError: ``ee_frame`` is not a frame of the model (the message lists them).
    """
    if urdf is not None and not isinstance(urdf, (str, os.PathLike)):
        raise URDFError(f"urdf must be a path to a URDF file or None, got {urdf!r}")
    if not isinstance(ee_frame, str):
        raise FrameNotFoundError(f"ee_frame must be a frame name (a string), got {ee_frame!r}")
    path = urdf_path("ppp") if urdf is None else _urdf_file(urdf)
    if isinstance(package_dirs, (str, os.PathLike)):
        package_dirs = [package_dirs]
    dirs = [str(Path(p)) for p in (package_dirs or [])]
    locked = _locked(locked_joints)
    if "example-robot-data" in str(path):
        try:
            extra = str(example_robot_data_dir())
        except URDFError:
            extra = None
        if extra is not None and extra not in dirs:
            dirs.append(extra)
    try:
        found = path.is_file()
    except OSError:
        found = False
    if not found:
        raise URDFError(f"URDF file not found: {path}")
    masses = not kinematics_only
    built = (
        _build(path, dirs, locked, masses)
        if cache is None
        else cache.built(path, dirs, locked, masses)
    )
    # Copies: every robot owns its model and geometry (the cache keeps the originals).
    model, visual, collision = pin.Model(built.model), built.visual.copy(), built.collision.copy()
    if not model.existFrame(ee_frame):
        valid = [frame.name for frame in model.frames]
        raise FrameNotFoundError(
            f"no frame {ee_frame!r} in {path.name}; {_frames(valid, ee_frame)}"
        )
    return Robot(
        model=model,
        data=model.createData(),
        visual_model=visual,
        collision_model=collision,
        ee_frame=ee_frame,
        ee_frame_id=model.getFrameId(ee_frame),
        urdf=path,
        package_dirs=tuple(dirs),
        locked_joints=locked,
    )
