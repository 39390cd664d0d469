"""Loading a URDF robot: a thin holder of Pinocchio's model, data and geometry (the checks
of the file are :mod:`ppp_pin.robot.urdf_checks`).

The robot object carries no kinematics, dynamics, plotting or viewing of its own: those are
free functions in :mod:`ppp_pin.kinematics`, :mod:`ppp_pin.dynamics`, :mod:`ppp_pin.plotting`
and :mod:`ppp_pin.viewer` that take a robot.
"""

from __future__ import annotations

import hashlib
import os
from collections import OrderedDict
from collections.abc import Sequence
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin

from ppp_pin import _validate
from ppp_pin.errors import DimensionError, FrameNotFoundError, InvalidArgumentError, URDFError
from ppp_pin.robot.urdf_checks import check_mechanics, check_urdf_file, few, with_default_limits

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
    return Path(__file__).resolve().parents[2] / "urdf"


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


def _frames(valid: Sequence[str], asked: Any) -> str:
    """``frames are [...]`` for a message, a long list cut (with the closest names first)."""
    import difflib

    close = difflib.get_close_matches(str(asked), valid, n=3) if len(valid) > 40 else []
    hint = f"closest: {close}; " if close else ""
    return f"{hint}frames are {few(valid, 40)}"


def check_dynamics(robot: Robot) -> None:
    """Raise the :class:`URDFError` :func:`load_robot` raises for a robot whose dynamics are
    undefined (a moving joint that moves no mass: add an ``<inertial>``), else nothing."""
    check_mechanics(robot.urdf, robot.locked_joints)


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
    check_urdf_file(path)
    patched = with_default_limits(path)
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
    check_mechanics(path, locked, masses)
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
